//! .fis export/import, the kernel's packed ANFIS, the controllers built on them,
//! and `quadtune train`'s handling of bad input.

mod common;
use common::{assert_bad_input, assert_ok, quadtune};

use quadtune::anfis::data::DataSet;
use quadtune::anfis::fis_file;
use quadtune::anfis::train::{genfis1, train, MfKind, TrainOptions};
use quadtune::anfis::Fis;
use quadtune::config::Config;
use quadtune::controllers::{flight_params, Controller, Families};
use quadtune::kernel::anfis_layout::pack;
use quadtune::kernel::params::UNIT_GAINS;
use quadtune::sim::record::fly_recorded;

fn trained(kind: MfKind, mfs: &[usize]) -> Fis {
    let mut d = DataSet::new(mfs.len());
    for i in 0..300 {
        let x: Vec<f64> = (0..mfs.len())
            .map(|k| ((i * (k + 3)) as f64 * 0.173).sin())
            .collect();
        let y = x
            .iter()
            .enumerate()
            .map(|(k, v)| (v * (k + 1) as f64).sin())
            .sum::<f64>();
        d.push(&x, y);
    }
    let init = genfis1("rt", &d, mfs, kind, &[]).unwrap();
    train(
        init,
        &d,
        None,
        &TrainOptions {
            epochs: 5,
            ..Default::default()
        },
    )
    .unwrap()
    .fis
}

#[test]
fn fis_round_trip_gives_the_same_outputs() {
    for (kind, mfs) in [(MfKind::Gauss, vec![3, 3]), (MfKind::Bell, vec![2, 3, 2])] {
        let fis = trained(kind, &mfs);
        let text = fis_file::to_fis_text(&fis);
        let back = fis_file::parse(&text).unwrap();
        assert_eq!(back, fis, "round trip changed the FIS");
        for i in 0..50 {
            let x: Vec<f64> = (0..mfs.len())
                .map(|k| (i as f64 * 0.31 + k as f64).cos() * 3.0)
                .collect();
            assert_eq!(back.eval(&x).to_bits(), fis.eval(&x).to_bits());
        }
        // MATLAB's layout: a Sugeno header, gaussmf/gbellmf inputs, linear outputs, one line per rule.
        assert!(text.contains("Type='sugeno'") && text.contains("DefuzzMethod='wtaver'"));
        assert!(text.contains("'linear',["));
        let rules: usize = mfs.iter().product();
        assert_eq!(
            text.lines().skip_while(|l| *l != "[Rules]").count() - 1,
            rules
        );
    }
}

#[test]
fn malformed_fis_files_name_the_line() {
    let good = fis_file::to_fis_text(&trained(MfKind::Gauss, &[3, 3]));
    let err = |t: String| format!("{:#}", fis_file::parse(&t).unwrap_err());
    let lines: Vec<&str> = good.lines().collect();
    let line_of = |needle: &str| lines.iter().position(|l| l.starts_with(needle)).unwrap() + 1;
    let l = line_of("MF2='in1mf2'");
    assert_eq!(
        err(good.replacen("'in1mf2':'gaussmf'", "'in1mf2':'trimf'", 1)),
        format!("line {l}: unsupported membership function 'trimf' (supported: gaussmf, gbellmf)")
    );
    let e = err(good.replacen("Type='sugeno'", "Type='mamdani'", 1));
    assert!(
        e.starts_with(&format!("line {}: only Sugeno", line_of("Type="))),
        "{e}"
    );
    let e = err(good.replace("1 1, 1 (1) : 1", "1 7, 1 (1) : 1"));
    assert!(e.contains("MF index 7 is outside 1..=3"), "{e}");
    let e = err(good.replacen("NumMFs=3", "NumMFs=4", 1));
    assert!(e.contains("declares NumMFs=4 but lists 3"), "{e}");
    let l = line_of("MF1='out1mf1'");
    let e = err(lines
        .iter()
        .enumerate()
        .map(|(i, s)| {
            if i + 1 == l {
                "MF1='out1mf1':'linear',[1 2]"
            } else {
                s
            }
        })
        .collect::<Vec<_>>()
        .join("\n"));
    assert_eq!(
        e,
        format!("line {l}: a linear output MF needs 3 coefficients, found 2")
    );
    assert!(err("[System]\nName='x'\n".into()).contains("section [System] has no Type"));
}

#[test]
fn packed_kernel_anfis_matches_the_f64_fis() {
    let fis = trained(MfKind::Gauss, &[3, 3]);
    let a = pack(&fis).unwrap();
    let mut worst = 0.0f64;
    for i in 0..400 {
        // Inside and far outside the training range.
        let e = ((i as f64) * 0.37).sin() * if i % 4 == 0 { 50.0 } else { 1.2 };
        let de = ((i as f64) * 0.73).cos() * if i % 5 == 0 { 80.0 } else { 1.2 };
        let want = fis.eval(&[e as f32 as f64, de as f32 as f64]);
        let got = quadtune::kernel::flight::anfis(&a, e as f32, de as f32) as f64;
        assert!(got.is_finite());
        worst = worst.max((got - want).abs() / (1.0 + want.abs()));
    }
    assert!(worst < 1e-5, "f32 kernel ANFIS vs f64: {worst:e}");
    assert!(pack(&trained(MfKind::Bell, &[3, 3])).is_err());
    assert!(pack(&trained(MfKind::Gauss, &[2, 3])).is_err());
}

/// Issue 3: ANFIS and ANFIS+I in the flight, against the PID flight.
#[test]
fn anfis_controllers_fly_like_the_pid() {
    let cfg = Config::default();
    let fam = Families::train(&cfg).unwrap();
    for r in &fam.reports {
        // The PD map is linear, which a first-order Sugeno ANFIS represents
        // exactly: measured ≤ 2.7e-16 for xy, z, att and 5.2e-11 for yaw (whose
        // ψ error is ~1e-6 rad, so its least squares is the worst conditioned).
        let bound = if r.family == "yaw" { 1e-10 } else { 1e-15 };
        assert!(
            r.check_rmse < bound,
            "{} checking RMSE {}",
            r.family,
            r.check_rmse
        );
    }
    let itae = |c: Controller| {
        fly_recorded(&flight_params(&cfg, c, Some(&fam)).unwrap(), &UNIT_GAINS).itae()
    };
    let pid = itae(Controller::Pid);
    let anfis = itae(Controller::Anfis);
    let anfis_i = itae(Controller::AnfisI);
    for c in 0..3 {
        // Measured ≤ 7.3e-6 (x), 4.9e-7 (y), 1.6e-7 (z).
        let rel = (anfis_i[c] - pid[c]).abs() / pid[c];
        assert!(
            rel < 2e-5,
            "ANFIS+I channel {c}: {} vs PID {}",
            anfis_i[c],
            pid[c]
        );
    }
    for c in 0..2 {
        // Measured 0.32 % (x) and 0.29 % (y): the ANFIS has no integral.
        let rel = (anfis[c] - pid[c]).abs() / pid[c];
        assert!(
            rel < 0.004,
            "ANFIS channel {c}: {} vs PID {}",
            anfis[c],
            pid[c]
        );
    }
    // Without the z integral the altitude loop no longer overshoots as much:
    // ANFIS's z ITAE is lower than PID's, as in the paper's Table 6 (0.35 vs 0.47).
    assert!(anfis[2] < pid[2], "ANFIS z {} vs PID {}", anfis[2], pid[2]);
}

#[test]
fn train_cli_rejects_bad_csv_and_writes_a_loadable_fis() {
    let dir = tempfile::tempdir().unwrap();
    let p = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    let cases = [
        (
            "ragged.csv",
            "1,2,3\n4,5\n",
            "line 2: expected 3 columns, found 2",
        ),
        (
            "text.csv",
            "1,2,3\n4,five,6\n",
            "line 2, column 2: \"five\" is not a number",
        ),
        (
            "nan.csv",
            "1,2,3\n4,NaN,6\n",
            "line 2, column 2: NaN is not a finite number",
        ),
        (
            "short.csv",
            "1,2,3\n4,5,6\n7,8,9\n",
            "training rows but the ANFIS has 27 consequent parameters",
        ),
    ];
    for (name, body, needle) in cases {
        std::fs::write(p(name), body).unwrap();
        let o = quadtune(&[
            "train",
            "--data",
            &p(name),
            "--split",
            "1",
            "--out",
            &p("m.fis"),
        ]);
        assert_bad_input(&o, needle);
        assert!(!dir.path().join("m.fis").exists(), "{name}");
    }
    let mut csv = String::from("a,b,y\n");
    for i in 0..200 {
        let (a, b) = ((i as f64 * 0.1).sin(), (i as f64 * 0.07).cos());
        csv += &format!("{a},{b},{}\n", a * b);
    }
    std::fs::write(p("ok.csv"), csv).unwrap();
    let o = quadtune(&[
        "train",
        "--data",
        &p("ok.csv"),
        "--epochs",
        "3",
        "--out",
        &p("m.fis"),
        "--report",
        &p("r.json"),
    ]);
    assert_ok(&o);
    let fis = fis_file::load(std::path::Path::new(&p("m.fis"))).unwrap();
    assert_eq!(fis.n_rules(), 9);
    let rep: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p("r.json")).unwrap()).unwrap();
    assert_eq!(rep["epochs"].as_array().unwrap().len(), 3);
    assert!(
        rep["epochs"][0]["train_rmse"].as_f64().is_some()
            && rep["epochs"][0]["check_rmse"].as_f64().is_some()
    );
    std::fs::write(p("bad.fis"), "[System]\nType='sugeno'\n").unwrap();
    let o = quadtune(&[
        "simulate",
        "--controller",
        "anfis",
        "--fis-dir",
        &p("nowhere"),
    ]);
    assert_bad_input(&o, "cannot read FIS file");
}
