//! `quadtune train`: a general ANFIS from any CSV (last column = output), and
//! `quadtune train-controllers`: the paper's four families from the PID flight.

use super::options::ConfigOpt;
use super::output::out;
use crate::anfis::data::DataSet;
use crate::anfis::fis_file;
use crate::anfis::train::{genfis1, train, MfKind, StepRule, TrainOptions};
use crate::controllers::Families;
use crate::error::{bad, bad_input};
use crate::fsutil::{ensure_dir, write_atomic};
use anyhow::Result;
use serde_json::json;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct TrainArgs {
    /// Training data: CSV, last column the output; an optional header row.
    #[arg(long, value_name = "FILE.csv")]
    pub data: PathBuf,
    /// Checking data (same columns); without it, `--split` holds some rows back.
    #[arg(long, value_name = "FILE.csv", conflicts_with = "split")]
    pub check: Option<PathBuf>,
    /// Fraction of the rows that train when no --check is given (the rest check); 1 = no checking.
    #[arg(long, default_value_t = 0.7)]
    pub split: f64,
    /// MFs per input: one number for all inputs, or a comma list (e.g. 3,2).
    #[arg(long, default_value = "3")]
    pub mfs: String,
    /// Membership-function shape.
    #[arg(long, value_enum, default_value = "gauss")]
    pub mf: MfKind,
    #[arg(long, default_value_t = 20)]
    pub epochs: usize,
    /// Initial step size of the premise gradient (MATLAB's default 0.01).
    #[arg(long, default_value_t = 0.01)]
    pub step: f64,
    /// Stop once the training RMSE reaches this.
    #[arg(long, default_value_t = 0.0)]
    pub goal: f64,
    /// Step-size rule: MathWorks' exactly, or quadtune 0.1's.
    #[arg(long, value_enum, default_value = "matlab")]
    pub step_rule: StepRule,
    /// Seeds the training/checking split.
    #[arg(long, default_value_t = 2020)]
    pub seed: u64,
    /// The trained FIS: `.fis` (MATLAB) or `.json`.
    #[arg(long, default_value = "model.fis")]
    pub out: PathBuf,
    /// Per-epoch `train_rmse` / `check_rmse` as JSON.
    #[arg(long, value_name = "FILE.json")]
    pub report: Option<PathBuf>,
}

fn parse_mfs(s: &str, n: usize) -> Result<Vec<usize>> {
    let v: Vec<usize> = s
        .split(',')
        .map(|t| {
            t.trim()
                .parse::<usize>()
                .map_err(|_| bad(format!("--mfs: {t:?} is not a whole number")))
        })
        .collect::<Result<_>>()?;
    if v.iter().any(|&m| m == 0) {
        return Err(bad(
            "--mfs: every input needs at least one membership function",
        ));
    }
    match v.len() {
        1 => Ok(vec![v[0]; n]),
        k if k == n => Ok(v),
        k => Err(bad(format!(
            "--mfs lists {k} counts but the data has {n} inputs"
        ))),
    }
}

pub fn run_train(a: TrainArgs) -> Result<()> {
    let ext = a.out.extension().and_then(|e| e.to_str()).unwrap_or("");
    if ext != "fis" && ext != "json" {
        return Err(bad(format!(
            "--out {}: the extension must be .fis or .json",
            a.out.display()
        )));
    }
    if !(a.goal.is_finite() && a.goal >= 0.0) {
        return Err(bad(format!(
            "--goal must be a finite number ≥ 0, got {}",
            a.goal
        )));
    }
    if !(a.split > 0.0 && a.split <= 1.0) {
        return Err(bad(format!("--split must be in (0, 1], got {}", a.split)));
    }
    let data = DataSet::load_csv(&a.data).map_err(bad_input)?;
    let (trn, chk) = match &a.check {
        Some(p) => (data, Some(DataSet::load_csv(p).map_err(bad_input)?)),
        None if a.split < 1.0 => {
            let (t, c) = data.split(a.split, a.seed);
            (t, if c.is_empty() { None } else { Some(c) })
        }
        None => (data, None),
    };
    let mfs = parse_mfs(&a.mfs, trn.n_inputs)?;
    crate::limits::admit_anfis("--mfs", &mfs, trn.len()).map_err(bad_input)?;
    crate::limits::admit_epochs("--epochs", a.epochs).map_err(bad_input)?;
    let name = a
        .out
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("fis")
        .to_string();
    let init = genfis1(&name, &trn, &mfs, a.mf, &[]).map_err(bad_input)?;
    let opts = TrainOptions {
        epochs: a.epochs,
        error_goal: a.goal,
        initial_step: a.step,
        step_rule: a.step_rule,
        ..Default::default()
    };
    let t = train(init, &trn, chk.as_ref(), &opts).map_err(bad_input)?;
    for h in &t.history {
        let ck = h
            .check_rmse
            .map(|v| format!("{v:.6}"))
            .unwrap_or_else(|| "—".into());
        out(&format!(
            "epoch {:>3}  train RMSE {:.6}  check RMSE {ck}  step {:.4}\n",
            h.epoch, h.train_rmse, h.step_size
        ));
    }
    out(&format!(
        "kept epoch {} ({} rules, {} training rows)\n",
        t.best_epoch,
        t.fis.n_rules(),
        trn.len()
    ));
    if ext == "fis" {
        fis_file::save(&t.fis, &a.out)?;
    } else {
        write_atomic(&a.out, serde_json::to_string_pretty(&t.fis)?.as_bytes())?;
    }
    if let Some(r) = &a.report {
        let rep =
            json!({ "best_epoch": t.best_epoch, "rules": t.fis.n_rules(), "epochs": t.history });
        write_atomic(r, serde_json::to_string_pretty(&rep)?.as_bytes())?;
    }
    out(&format!("wrote {}\n", a.out.display()));
    Ok(())
}

#[derive(Debug, clap::Args)]
pub struct TrainControllersArgs {
    #[command(flatten)]
    pub config: ConfigOpt,
    /// Output directory: {xy,z,att,yaw}.fis and .json, the training data, report.json.
    #[arg(long, default_value = "out/controllers")]
    pub out: PathBuf,
}

pub fn run_train_controllers(a: TrainControllersArgs) -> Result<()> {
    let cfg = a.config.load()?;
    let fam = Families::train(&cfg)?;
    ensure_dir(&a.out)?;
    fam.write_dir(&a.out)?;
    out(&format!(
        "{:<6}{:>9}{:>14}{:>14}{:>7}\n",
        "family", "samples", "train RMSE", "check RMSE", "epoch"
    ));
    for r in &fam.reports {
        out(&format!(
            "{:<6}{:>9}{:>14.3e}{:>14.3e}{:>7}\n",
            r.family, r.samples, r.train_rmse, r.check_rmse, r.best_epoch
        ));
    }
    out(&format!("wrote {}\n", a.out.display()));
    Ok(())
}
