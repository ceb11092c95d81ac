//! docs/design.md §12's search spaces: the box centres are the paper's controllers
//! bit for bit, the bounds hold (widths positive at every corner), the
//! tuned full ANFIS exports as .fis files that load back to the controller's
//! outputs, and bad space settings are refused with one line.

mod common;
use common::{assert_bad_input, assert_ok, read, tune_cmd, write_config};
use quadtune::anfis::{fis_file, Mf};
use quadtune::config::{Config, SpaceKind};
use quadtune::controllers::{flight_params, Controller, Families};
use quadtune::kernel::anfis_layout::{pack, DE_WIDTHS, E_WIDTHS};
use quadtune::tune::space::{Space, ANFIS_DIMENSIONS};

fn trained() -> (Config, Families) {
    let mut cfg = Config::default();
    cfg.sim.horizon = 4.0;
    let fam = Families::train(&cfg).unwrap();
    (cfg, fam)
}

#[test]
fn each_box_is_centred_on_the_paper_s_controller_bit_for_bit() {
    let (cfg, fam) = trained();
    let pid = Space::new(SpaceKind::Pid, &cfg, &fam).unwrap();
    assert_eq!(pid.dim(), 12);
    let centre: Vec<f64> = (0..12)
        .map(|d| (pid.lower[d] + pid.upper[d]) / 2.0)
        .collect();
    assert!(centre.iter().all(|c| *c == 0.0));
    let (_, c) = pid.controller(&centre).unwrap();
    let table4 = flight_params(&cfg, Controller::Pid, Some(&fam)).unwrap();
    assert_eq!(c.unwrap().pid, table4.pid, "pid centre = Table 4");
    // The box reaches pid_factor either way, signs kept (y's gains negative).
    let (_, hi) = pid.controller(&pid.upper).unwrap();
    let hi = hi.unwrap();
    assert!((hi.pid[0][0] / table4.pid[0][0] - 25.0).abs() < 1e-4);
    assert!(hi.pid[1][0] < 0.0 && hi.pid[1][2] < 0.0);
    assert_eq!(hi.pid[0][1], 0.0, "a zero Table 4 gain stays zero");

    let anfis = Space::new(SpaceKind::Anfis, &cfg, &fam).unwrap();
    assert_eq!(anfis.dim(), ANFIS_DIMENSIONS);
    assert_eq!(ANFIS_DIMENSIONS, 172);
    let mut x = vec![0.0; ANFIS_DIMENSIONS];
    x[..12].copy_from_slice(&[1.0; 12]);
    let (gains, c) = anfis.controller(&x).unwrap();
    let c = c.unwrap();
    assert_eq!(gains, [1.0; 12]);
    assert_eq!(
        c.anfis,
        fam.packed().unwrap(),
        "anfis centre = the trained FIS"
    );
    assert_eq!(
        c.pid,
        flight_params(&cfg, Controller::AnfisI, Some(&fam))
            .unwrap()
            .pid
    );
}

#[test]
fn anfis_widths_stay_positive_and_every_number_in_its_bounds_at_the_corners() {
    let (cfg, fam) = trained();
    let space = Space::new(SpaceKind::Anfis, &cfg, &fam).unwrap();
    for corner in [&space.lower, &space.upper] {
        let fis = space.fis(corner);
        for (f, tuned) in fis.iter().enumerate() {
            for (inp, inp0) in tuned.inputs.iter().zip(&fam.fis[f].inputs) {
                let range = inp0.range[1] - inp0.range[0];
                for (mf, mf0) in inp.mfs.iter().zip(&inp0.mfs) {
                    let (Mf::Gauss { sigma, c }, Mf::Gauss { sigma: s0, c: c0 }) = (*mf, *mf0)
                    else {
                        panic!("gaussmf expected");
                    };
                    assert!(sigma > 0.0);
                    let ratio = sigma / s0;
                    assert!(
                        ratio >= 1.0 / 3.0 - 1e-12 && ratio <= 3.0 + 1e-12,
                        "{ratio}"
                    );
                    assert!((c - c0).abs() <= 0.5 * range * (1.0 + 1e-12));
                }
            }
            let block = pack(tuned).unwrap();
            for w in (0..3).flat_map(|j| [block[E_WIDTHS + j], block[DE_WIDTHS + j]]) {
                assert!(w.is_finite() && w > 0.0, "1/(2σ²) = {w}");
            }
        }
    }
    // Random points stay inside the box.
    for p in space.random_points(50, 3) {
        assert!(p
            .iter()
            .zip(space.lower.iter().zip(&space.upper))
            .all(|(v, (lo, hi))| v >= lo && v <= hi));
    }
}

#[test]
fn a_batch_with_the_wrong_number_of_controllers_is_an_error() {
    use quadtune::backend::{cpu::CpuBackend, Backend, Batch};
    let (cfg, fam) = trained();
    let space = Space::new(SpaceKind::Pid, &cfg, &fam).unwrap();
    let sc =
        quadtune::tune::problem::tuning_scenarios_of(&cfg, Some(&fam), Controller::Pid).unwrap();
    let (gains, ctl) = space.flown(&space.random_points(3, 1)).unwrap();
    let err = CpuBackend::new(1)
        .unwrap()
        .run(&Batch::new(&sc, &gains).with_controllers(&ctl[..2]))
        .unwrap_err();
    assert!(
        format!("{err}").contains("2 controllers for 3 particles"),
        "{err}"
    );
}

/// `tune --space anfis`: the best point lies in the box, every tuned width
/// is positive, and the exported pso_anfis_*.fis load back to exactly the
/// scaled FIS and to the kernel's controller output.
#[test]
fn tune_space_anfis_keeps_its_bounds_and_exports_fis_that_load_back() {
    let dir = tempfile::tempdir().unwrap();
    let cfg_path = write_config(
        dir.path(),
        "anfis.toml",
        "[sim]\nhorizon = 3.0\n[payload]\nat = 1.5\n[pso]\nparticles = 24\niterations = 3\n",
    );
    let out = dir.path().join("out");
    assert_ok(&tune_cmd(&cfg_path, &out, &["--space", "anfis"]));
    let beyond: serde_json::Value =
        serde_json::from_slice(&read(&out.join("beyond.json"))).unwrap();
    assert!(
        beyond["spaces"]["pid"].is_null(),
        "--space anfis tunes scaling and anfis only"
    );
    let a = &beyond["spaces"]["anfis"];
    assert_eq!(a["dimensions"], 172);
    assert_eq!(a["flights"], 72);
    let best: Vec<f64> = a["best"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();

    let mut cfg =
        Config::from_toml_str(&String::from_utf8(read(&cfg_path)).unwrap(), "test").unwrap();
    cfg.tune.spaces = vec![SpaceKind::Scaling, SpaceKind::Anfis];
    let fam = Families::train(&cfg).unwrap();
    let space = Space::new(SpaceKind::Anfis, &cfg, &fam).unwrap();
    assert!(best
        .iter()
        .zip(space.lower.iter().zip(&space.upper))
        .all(|(v, (lo, hi))| v >= lo && v <= hi));
    let (gains, ctl) = space.controller(&best).unwrap();
    let ctl = ctl.unwrap();
    for (f, name) in ["xy", "z", "att", "yaw"].iter().enumerate() {
        let loaded =
            fis_file::load(&out.join(format!("controllers/pso_anfis_{name}.fis"))).unwrap();
        for inp in &loaded.inputs {
            for mf in &inp.mfs {
                let Mf::Gauss { sigma, .. } = *mf else {
                    panic!()
                };
                assert!(sigma > 0.0, "{name}: σ = {sigma}");
            }
        }
        let g = &gains[3 * f..3 * f + 3];
        let shape = &space.fis(&best)[f];
        let scaled = shape
            .scaled(&[g[0] as f64, g[1] as f64], g[2] as f64)
            .unwrap();
        // A 5 × 5 grid over the trained inputs' ranges (in the FIS's own units).
        let (re, rde) = (shape.inputs[0].range, shape.inputs[1].range);
        for k in 0..25 {
            let e = re[0] + (width(re) * (k % 5) as f64) / 4.0;
            let de = rde[0] + (width(rde) * (k / 5) as f64) / 4.0;
            let (e, de) = (e / g[0] as f64, de / g[1] as f64);
            // The file is the scaled FIS, digit for digit.
            assert_eq!(
                loaded.eval(&[e, de]),
                scaled.eval(&[e, de]),
                "{name} at ({e}, {de})"
            );
            // And what the kernel flies: Gu·A(Ge·e, Gd·ė) with the particle's block.
            let kernel = g[2]
                * quadtune::kernel::flight::anfis(&ctl.anfis[f], g[0] * e as f32, g[1] * de as f32);
            let want = loaded.eval(&[e, de]);
            assert!(
                (kernel as f64 - want).abs() <= 1e-4 * want.abs().max(1e-3),
                "{name}: kernel {kernel} vs .fis {want}"
            );
        }
    }
}

fn width(r: [f64; 2]) -> f64 {
    r[1] - r[0]
}

#[test]
fn bad_space_settings_are_refused_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    for (body, needle) in [
        (
            "[tune]\nspaces = [\"pid\"]\n",
            "tune.spaces must include \"scaling\"",
        ),
        (
            "[tune]\nspaces = [\"scaling\", \"pid\", \"pid\"]\n",
            "must not repeat",
        ),
        (
            "[space]\nwidth_factor = 0.5\n",
            "space.width_factor must be a finite number of at least 1",
        ),
        ("[space]\ncentre_span = -1.0\n", "space.centre_span"),
        ("[study]\nseeds = 0\n", "study.seeds must be at least 1"),
    ] {
        let cfg = write_config(dir.path(), "bad.toml", body);
        assert_bad_input(&tune_cmd(&cfg, &out, &[]), needle);
    }
    let cfg = write_config(dir.path(), "ok.toml", "");
    let o = tune_cmd(&cfg, &out, &["--space", "fuzzy"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(common::stderr(&o).contains("invalid value 'fuzzy' for '--space"));
    assert!(!out.join("results.json").exists());
}
