//! Admission before allocation: sizes a hurried user types are refused in
//! one line with exit status 2, naming the option and the limit — never an
//! allocation failure (SIGABRT) or a panic (exit 101).

mod common;
use common::{assert_bad_input, quadtune, write_config};

#[test]
fn huge_swarms_are_refused_before_anything_is_allocated() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let o = out.to_str().unwrap();
    assert_bad_input(
        &quadtune(&["tune", "--particles", "100000000000", "--out", o]),
        "pso.particles (--particles) is 100000000000; at most 16777216 particles are allowed",
    );
    assert_bad_input(
        &quadtune(&["tune", "--iterations", "99999999999", "--out", o]),
        "pso.iterations (--iterations) is 99999999999; at most 1000000",
    );
    assert_bad_input(
        &quadtune(&["verify", "--particles", "99999999999"]),
        "--particles is 99999999999; at most 16777216",
    );
    assert!(!out.exists(), "nothing may be written for bad input");
}

#[test]
fn bench_sizes_go_through_the_same_limits() {
    assert_bad_input(
        &quadtune(&["bench", "--device", "cpu", "--steps", "20000000"]),
        "--steps gives 20000000 steps; at most 2^24 = 16777216 are allowed",
    );
    assert_bad_input(
        &quadtune(&["bench", "--device", "cpu", "--steps", "0"]),
        "--steps must be at least 1 step",
    );
    assert_bad_input(
        &quadtune(&["bench", "--device", "cpu", "--particles", "500,0"]),
        "--particles must be at least 1",
    );
    assert_bad_input(
        &quadtune(&["bench", "--device", "cpu", "--particles", "50000000000"]),
        "--particles is 50000000000; at most 16777216",
    );
}

#[test]
fn rule_explosions_and_wide_csvs_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let mut csv = String::new();
    for i in 0..40 {
        let row: Vec<String> = (0..7)
            .map(|j| format!("{}", (i * 7 + j) as f64 * 0.1))
            .collect();
        csv += &(row.join(",") + "\n");
    }
    let data = write_config(dir.path(), "six.csv", &csv);
    let model = dir.path().join("m.fis");
    let train = |extra: &[&str]| {
        let mut args = vec![
            "train",
            "--data",
            data.to_str().unwrap(),
            "--out",
            model.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        quadtune(&args)
    };
    assert_bad_input(
        &train(&["--mfs", "50"]),
        "--mfs: 50×50×50×50×50×50 MFs over 6 inputs give 15625000000 rules; at most 65536 are allowed",
    );
    assert_bad_input(
        &train(&["--mfs", "100000000000"]),
        "give more than 2^64 rules",
    );
    assert_bad_input(
        &train(&["--mfs", "2", "--epochs", "0"]),
        "--epochs must be at least 1",
    );
    assert_bad_input(
        &train(&["--mfs", "2", "--epochs", "5000000"]),
        "--epochs is 5000000; at most 1000000",
    );
    let wide = write_config(dir.path(), "wide.csv", &(vec!["1"; 200].join(",") + "\n"));
    assert_bad_input(
        &quadtune(&[
            "train",
            "--data",
            wide.to_str().unwrap(),
            "--out",
            model.to_str().unwrap(),
        ]),
        "200 columns; at most 64 inputs and one output are allowed",
    );
    assert!(!model.exists());
}

#[test]
fn config_sizes_are_refused_with_the_field_named() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write_config(dir.path(), "long.toml", "[sim]\nhorizon = 1e9\n");
    assert_bad_input(
        &quadtune(&["simulate", "--config", cfg.to_str().unwrap()]),
        "sim.horizon / sim.dt gives 1000000000000 steps; at most 2^24",
    );
    let cfg = write_config(dir.path(), "epochs.toml", "[anfis]\nepochs = 99999999\n");
    assert_bad_input(
        &quadtune(&["simulate", "--config", cfg.to_str().unwrap()]),
        "anfis.epochs is 99999999; at most 1000000",
    );
    // The mining pool is a scenario count like the others: refused before
    // the pool is drawn (it once aborted on a 672 GB allocation).
    let out = dir.path().join("mined");
    let cfg = write_config(
        dir.path(),
        "pool.toml",
        "[ensemble]\ntraining = 4\nholdout = 4\nmining = { pool = 1000000000, add = 4, every = 2, cap = 16 }\n",
    );
    assert_bad_input(
        &quadtune(&[
            "tune",
            "--config",
            cfg.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]),
        "ensemble.mining.pool is 1000000000; at most 65536 scenarios are allowed",
    );
    assert!(!out.exists(), "nothing may be written for bad input");
}

/// A controller directory whose FIS has a width 1/(2σ²) would overflow in
/// the f32 kernel: refused at import, naming the file.
#[test]
fn a_fis_with_a_tiny_width_is_refused_at_import() {
    let dir = tempfile::tempdir().unwrap();
    let fis_dir = dir.path().join("fis");
    common::assert_ok(&quadtune(&[
        "train-controllers",
        "--out",
        fis_dir.to_str().unwrap(),
    ]));
    let xy = fis_dir.join("controllers/xy.fis");
    let text = std::fs::read_to_string(&xy).unwrap();
    let at = text.find("'gaussmf',[").unwrap() + "'gaussmf',[".len();
    let end = at + text[at..].find(' ').unwrap();
    std::fs::write(&xy, format!("{}1e-30{}", &text[..at], &text[end..])).unwrap();
    assert_bad_input(
        &quadtune(&[
            "simulate",
            "--controller",
            "anfis",
            "--fis-dir",
            fis_dir.to_str().unwrap(),
            "--out",
            dir.path().join("o").to_str().unwrap(),
        ]),
        "xy.fis",
    );
    let o = quadtune(&[
        "simulate",
        "--controller",
        "anfis",
        "--fis-dir",
        fis_dir.to_str().unwrap(),
        "--out",
        dir.path().join("o").to_str().unwrap(),
    ]);
    assert!(
        common::stderr(&o).contains("is below 1e-15 (1/(2σ²) would overflow)"),
        "{}",
        common::stderr(&o)
    );
}

/// Numbers clap accepts but the rest cannot hold: a seed past TOML's signed
/// 64-bit integers, a NaN training goal.
#[test]
fn out_of_range_numbers_on_the_command_line_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    assert_bad_input(
        &quadtune(&[
            "tune",
            "--seed",
            "18446744073709551615",
            "--out",
            dir.path().join("o").to_str().unwrap(),
        ]),
        "pso.seed (--seed) is 18446744073709551615; at most 9223372036854775807",
    );
    let data = write_config(dir.path(), "d.csv", "1,2\n2,3\n3,5\n4,4\n");
    assert_bad_input(
        &quadtune(&["train", "--data", data.to_str().unwrap(), "--goal", "nan"]),
        "--goal must be a finite number ≥ 0, got NaN",
    );
}

/// An endless or binary "file" (a device) is refused after its limit, not
/// read until memory runs out.
#[cfg(unix)]
#[test]
fn endless_and_binary_inputs_are_refused_quickly() {
    assert_bad_input(
        &quadtune(&["simulate", "--config", "/dev/zero"]),
        "config file /dev/zero is larger than 1048576 bytes; it is not read",
    );
    assert_bad_input(
        &quadtune(&["train", "--data", "/dev/zero"]),
        "data file /dev/zero is larger than 1073741824 bytes",
    );
    let dir = tempfile::tempdir().unwrap();
    let bin = dir.path().join("bin.toml");
    std::fs::write(&bin, [0xff, 0xfe, 0x00, 0x80]).unwrap();
    assert_bad_input(
        &quadtune(&["simulate", "--config", bin.to_str().unwrap()]),
        "is not UTF-8 text",
    );
}
