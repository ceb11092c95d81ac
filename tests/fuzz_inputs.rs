//! Property-based tests of everything quadtune reads: arbitrary bytes and
//! structured mutations of config TOML, CSV, `.fis`, model JSON and
//! checkpoints give `Ok` or a clean error — one non-empty line, never a
//! panic — and the round trips (`.fis` write → read, checkpoint write →
//! read) are identities. Through the command line, a refused input exits 2
//! with that one line on stderr, nothing on stdout and nothing written.
//! Seeded and bounded (a few hundred cases each) so CI stays fast and a
//! failure reproduces.

use proptest::prelude::*;
use proptest::strategy::ValueTree;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use quadtune::anfis::data::DataSet;
use quadtune::anfis::fis_file;
use quadtune::anfis::train::{genfis1, MfKind};
use quadtune::anfis::{Fis, Mf};
use quadtune::swarm::checkpoint;
use quadtune::swarm::problem::FnProblem;
use quadtune::swarm::pso::{Pso, PsoSettings};
use quadtune::swarm::solver::Solver;
use quadtune::swarm::state::PsoState;

mod common;

/// A refusal as a user sees it: one line, not empty, no panic.
fn clean<T>(r: &anyhow::Result<T>) -> Result<(), TestCaseError> {
    if let Err(e) = r {
        let msg = format!("{e:#}");
        prop_assert!(!msg.trim().is_empty(), "an empty error");
        prop_assert!(!msg.contains('\n'), "more than one line: {}", msg);
        prop_assert!(!msg.contains("panicked"), "{}", msg);
    }
    Ok(())
}

/// The checkpoint identity these tests write and expect.
fn id(fingerprint: &str) -> checkpoint::CheckpointId {
    checkpoint::CheckpointId {
        producer: "test".into(),
        space: "box".into(),
        fingerprint: fingerprint.into(),
    }
}

/// A runner with a fixed seed and `cases` cases, no persistence files.
fn runner(cases: u32, seed: u8) -> TestRunner {
    let config = Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    };
    TestRunner::new_with_rng(
        config,
        TestRng::from_seed(RngAlgorithm::XorShift, &[seed; 16]),
    )
}

/// Mutations of a valid text: replace, insert or delete a few bytes, or
/// cut it short; the result is made valid UTF-8 lossily.
fn mutated(base: String) -> impl Strategy<Value = String> {
    let n = base.len().max(1);
    let edit = (0..n, any::<u8>(), 0u8..4);
    proptest::collection::vec(edit, 1..6).prop_map(move |edits| {
        let mut b = base.clone().into_bytes();
        for (at, byte, kind) in edits {
            let at = at.min(b.len());
            match kind {
                0 if at < b.len() => b[at] = byte,
                1 => b.insert(at, byte),
                2 if at < b.len() => {
                    b.remove(at);
                }
                _ => b.truncate(at),
            }
        }
        String::from_utf8_lossy(&b).into_owned()
    })
}

/// Tokens a hurried user types where a number belongs.
fn odd_value() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("1e308".to_string()),
        Just("-1".to_string()),
        Just("0".to_string()),
        Just("18446744073709551615".to_string()),
        Just("\"x\"".to_string()),
        Just("[]".to_string()),
        Just("{}".to_string()),
        any::<i64>().prop_map(|v| v.to_string()),
        any::<f64>().prop_map(|v| format!("{v:e}")),
    ]
}

#[test]
fn any_config_text_is_ok_or_a_clean_error() {
    let default = quadtune::config::DEFAULT_TOML.to_string();
    let mut r = runner(300, 1);
    r.run(&mutated(default.clone()), |text| {
        clean(&quadtune::config::Config::from_toml_str(&text, "fuzz"))
    })
    .unwrap();
    r.run(&".{0,400}", |text| {
        clean(&quadtune::config::Config::from_toml_str(&text, "fuzz"))
    })
    .unwrap();
    // Every value of the default replaced, one at a time, by an odd one.
    let lines: Vec<&str> = default.lines().collect();
    let values: Vec<usize> = (0..lines.len())
        .filter(|&i| lines[i].contains(" = ") && !lines[i].trim_start().starts_with('#'))
        .collect();
    r.run(&(0..values.len(), odd_value()), |(k, v)| {
        let i = values[k];
        let (key, _) = lines[i].split_once(" = ").unwrap();
        let mut text: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
        text[i] = format!("{key} = {v}");
        match quadtune::config::Config::from_toml_str(&text.join("\n"), "fuzz") {
            Ok(cfg) => prop_assert!(cfg.validate().is_ok()),
            Err(e) => {
                let msg = format!("{e:#}");
                prop_assert!(!msg.contains('\n'), "{}", msg);
            }
        }
        Ok(())
    })
    .unwrap();
}

fn csv_text() -> impl Strategy<Value = String> {
    let cell = prop_oneof![
        any::<f64>().prop_map(|v| v.to_string()),
        (-5i32..5).prop_map(|v| v.to_string()),
        Just("NaN".to_string()),
        Just("x".to_string()),
        Just("".to_string()),
    ];
    let row = proptest::collection::vec(cell, 0..5).prop_map(|c| c.join(","));
    proptest::collection::vec(row, 0..12).prop_map(|r| r.join("\n"))
}

#[test]
fn any_csv_is_ok_or_a_clean_error() {
    let mut r = runner(400, 2);
    r.run(&csv_text(), |text| {
        let parsed = DataSet::parse_csv(&text);
        clean(&parsed)?;
        if let Ok(d) = parsed {
            prop_assert!(d.n_inputs >= 1 && !d.is_empty());
            prop_assert!(d.x.iter().chain(&d.y).all(|v| v.is_finite()));
        }
        Ok(())
    })
    .unwrap();
    r.run(&proptest::collection::vec(any::<u8>(), 0..300), |bytes| {
        clean(&DataSet::parse_csv(&String::from_utf8_lossy(&bytes)))
    })
    .unwrap();
}

/// A small trained-shape FIS with arbitrary (valid) parameters.
fn fis_strategy() -> impl Strategy<Value = Fis> {
    let mfs = proptest::collection::vec(1usize..4, 1..4);
    (mfs, any::<bool>()).prop_flat_map(|(mfs, bell)| {
        let mut d = DataSet::new(mfs.len());
        for i in 0..40 {
            let row: Vec<f64> = (0..mfs.len())
                .map(|j| ((i * (j + 3)) % 17) as f64)
                .collect();
            d.push(&row, i as f64);
        }
        let kind = if bell { MfKind::Bell } else { MfKind::Gauss };
        let base = genfis1("p", &d, &mfs, kind, &[]).unwrap();
        let n_params: usize = base.inputs.iter().map(|i| i.mfs.len() * 3).sum::<usize>()
            + base.n_rules() * (base.n_inputs() + 1);
        proptest::collection::vec(-1e6f64..1e6, n_params).prop_map(move |p| {
            let mut f = base.clone();
            let mut k = 0;
            let mut next = || {
                k += 1;
                p[k - 1]
            };
            for inp in &mut f.inputs {
                for mf in &mut inp.mfs {
                    let (w, c, b) = (next().abs() + 1e-3, next(), next().abs() % 10.0 + 0.1);
                    *mf = match mf {
                        Mf::Gauss { .. } => Mf::Gauss { sigma: w, c },
                        Mf::Bell { .. } => Mf::Bell { a: w, b, c },
                    };
                }
            }
            for cons in &mut f.consequents {
                for v in cons.iter_mut() {
                    *v = next();
                }
            }
            f
        })
    })
}

#[test]
fn fis_files_round_trip_and_any_mutation_is_ok_or_a_clean_error() {
    let mut r = runner(150, 3);
    r.run(&fis_strategy(), |fis| {
        let text = fis_file::to_fis_text(&fis);
        let back = fis_file::parse(&text).map_err(|e| TestCaseError::fail(format!("{e:#}")))?;
        prop_assert_eq!(&back, &fis);
        let json = serde_json::to_string(&fis).unwrap();
        prop_assert_eq!(&fis_file::parse_json(&json).unwrap(), &fis);
        Ok(())
    })
    .unwrap();
    let valid = {
        let mut rr = runner(1, 4);
        fis_strategy().new_tree(&mut rr).unwrap().current()
    };
    let text = fis_file::to_fis_text(&valid);
    r.run(&mutated(text), |t| {
        let parsed = fis_file::parse(&t);
        clean(&parsed)?;
        if let Ok(f) = parsed {
            prop_assert!(f.validate().is_ok());
        }
        Ok(())
    })
    .unwrap();
    let json = serde_json::to_string(&valid).unwrap();
    r.run(&mutated(json), |t| {
        let parsed = fis_file::parse_json(&t);
        clean(&parsed)?;
        if let Ok(f) = parsed {
            prop_assert!(f.validate().is_ok());
        }
        Ok(())
    })
    .unwrap();
    r.run(&proptest::collection::vec(any::<u8>(), 0..400), |bytes| {
        let t = String::from_utf8_lossy(&bytes);
        clean(&fis_file::parse(&t))?;
        clean(&fis_file::parse_json(&t))
    })
    .unwrap();
}

#[test]
fn tiny_widths_and_absurd_parameters_are_refused_at_import() {
    let mut d = DataSet::new(1);
    for i in 0..10 {
        d.push(&[i as f64], i as f64);
    }
    let base = genfis1("t", &d, &[2], MfKind::Gauss, &[]).unwrap();
    let text = fis_file::to_fis_text(&base);
    let sigma = match base.inputs[0].mfs[0] {
        Mf::Gauss { sigma, .. } => sigma,
        _ => unreachable!(),
    };
    let tiny = text.replacen(&format!("[{sigma}"), "[1e-30", 1);
    assert_ne!(tiny, text);
    let e = format!("{:#}", fis_file::parse(&tiny).unwrap_err());
    assert!(e.contains("below 1e-15"), "{e}");
    let mut huge = base.clone();
    huge.consequents[0][0] = 1e300;
    let e = format!(
        "{:#}",
        fis_file::parse(&fis_file::to_fis_text(&huge)).unwrap_err()
    );
    assert!(e.contains("beyond ±1e15"), "{e}");
}

fn pso_state(particles: usize, dim: usize, seed: u64) -> (PsoSettings, PsoState) {
    let settings = PsoSettings {
        particles,
        iterations: 3,
        seed,
        ..Default::default()
    };
    let pso = Pso::new(settings.clone()).unwrap();
    let p = FnProblem::new(vec![-1.0; dim], vec![2.0; dim], |x: &[f64]| x[0]);
    (settings, pso.init(&p).unwrap())
}

#[test]
fn checkpoints_round_trip_and_any_mutation_is_ok_or_a_clean_error() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ck.json");
    let mut r = runner(60, 5);
    r.run(&(1usize..6, 1usize..5, any::<u64>()), |(n, dim, seed)| {
        let (settings, mut state) = pso_state(n, dim, seed);
        state.best_cost = f64::INFINITY;
        checkpoint::save(&path, &id("fp"), &settings, &state).unwrap();
        let back: PsoState = checkpoint::load(&path, &id("fp"), &settings).unwrap();
        prop_assert_eq!(back, state);
        Ok(())
    })
    .unwrap();
    let (settings, state) = pso_state(3, 2, 9);
    checkpoint::save(&path, &id("fp"), &settings, &state).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let pso = Pso::new(settings.clone()).unwrap();
    let problem = FnProblem::new(vec![-1.0; 2], vec![2.0; 2], |x: &[f64]| x[0]);
    let mut r = runner(300, 6);
    r.run(&mutated(text), |t| {
        std::fs::write(&path, t).unwrap();
        let loaded = checkpoint::load::<PsoSettings, PsoState>(&path, &id("fp"), &settings);
        clean(&loaded)?;
        if let Ok(st) = loaded {
            // Whatever loads is either refused by the solver or runs cleanly.
            if pso.check_state(&problem, &st).is_ok() {
                let mut p = FnProblem::new(vec![-1.0; 2], vec![2.0; 2], |x: &[f64]| x[0]);
                let _ = quadtune::swarm::executor::Executor::new(&pso, &mut p).run(Some(st));
            }
        }
        Ok(())
    })
    .unwrap();
}

/// Mutated configs, CSVs and `.fis` files through the command line: what the
/// library refuses, the binary refuses with exit 2, the library's message as
/// its one line on stderr, nothing on stdout, and nothing written where it
/// was told to write.
#[test]
fn refused_inputs_exit_2_with_one_line_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("input");
    let out = dir.path().join("out");
    let refused = |o: &std::process::Output, msg: &str| -> Result<(), TestCaseError> {
        let err = common::stderr(o);
        prop_assert_eq!(o.status.code(), Some(2), "{}", err);
        prop_assert_eq!(err.trim_end().lines().count(), 1, "{}", err);
        prop_assert!(err.contains(msg.trim()), "{:?} lacks {:?}", err, msg);
        prop_assert!(o.stdout.is_empty(), "stdout: {}", common::stdout(o));
        prop_assert!(!out.exists(), "{} was written", out.display());
        Ok(())
    };
    let s = |p: &std::path::Path| p.to_str().unwrap().to_string();
    let (refusals, cases) = (std::cell::Cell::new(0), std::cell::Cell::new(0));
    // Configs: tune refuses before it writes anything.
    let mut r = runner(40, 7);
    r.run(
        &mutated(quadtune::config::DEFAULT_TOML.to_string()),
        |text| {
            cases.set(cases.get() + 1);
            std::fs::write(&file, &text).unwrap();
            match quadtune::config::Config::from_toml_str(&text, &s(&file)) {
                Err(e) => {
                    refusals.set(refusals.get() + 1);
                    let o = common::quadtune(&[
                        "tune",
                        "--config",
                        &s(&file),
                        "--out",
                        &s(&out),
                        "--quiet",
                    ]);
                    refused(&o, &format!("{e:#}"))
                }
                Ok(_) => {
                    let o = common::quadtune(&["config", "--config", &s(&file)]);
                    prop_assert_eq!(o.status.code(), Some(0), "{}", common::stderr(&o));
                    Ok(())
                }
            }
        },
    )
    .unwrap();
    // Training data: train refuses and writes no model.
    let model = out.join("m.fis");
    let mut r = runner(40, 8);
    r.run(&csv_text(), |text| {
        cases.set(cases.get() + 1);
        std::fs::write(&file, &text).unwrap();
        if let Err(e) = DataSet::parse_csv(&text) {
            refusals.set(refusals.get() + 1);
            let o = common::quadtune(&["train", "--data", &s(&file), "--out", &s(&model)]);
            refused(&o, &format!("{e:#}"))?;
        }
        Ok(())
    })
    .unwrap();
    // A controller's .fis: simulate refuses and writes no flight.
    let fis_dir = dir.path().join("fis");
    common::assert_ok(&common::quadtune(&[
        "train-controllers",
        "--out",
        &s(&fis_dir),
    ]));
    let xy = fis_dir.join("controllers/xy.fis");
    let good = std::fs::read_to_string(&xy).unwrap();
    let mut r = runner(40, 9);
    r.run(&mutated(good), |text| {
        cases.set(cases.get() + 1);
        std::fs::write(&xy, &text).unwrap();
        if let Err(e) = fis_file::parse(&text) {
            refusals.set(refusals.get() + 1);
            let o = common::quadtune(&[
                "simulate",
                "--controller",
                "anfis",
                "--fis-dir",
                &s(&fis_dir),
                "--out",
                &s(&out),
            ]);
            let msg = format!("{e:#}");
            // The command names the file before the parser's message.
            refused(&o, msg.rsplit(": ").next().unwrap())?;
        }
        Ok(())
    })
    .unwrap();
    let (refusals, cases) = (refusals.get(), cases.get());
    assert!(
        refusals * 3 >= cases,
        "{refusals} of {cases} mutations refused: too few to test refusals"
    );
}
