//! The four controller ANFIS (xy, z, att, yaw) and the data they learn.
//!
//! Training target (`anfis.target`, default "pd"): u is each channel's **PD
//! part** kp·e + kd·ė (z without its m·g feed-forward). The integral is what
//! ANFIS+I keeps beside the ANFIS, so ANFIS+I ≈ PID and ANFIS alone is the
//! PID without its integral — which is what the paper's Table 6 shows
//! (ANFIS+I's row matches PID's; ANFIS's z row differs). y is mirrored into
//! the xy family (u·s_y with s_y = −1); φ and θ are pooled into att.

use crate::anfis::data::DataSet;
use crate::anfis::train::{genfis1, train, EpochRecord, MfKind, TrainOptions};
use crate::anfis::{fis_file, Fis};
use crate::channels::{CHANNEL_FAMILY, CHANNEL_SIGN, FAMILIES};
use crate::config::{Config, TrainTarget};
use crate::fsutil::outdir;
use crate::fsutil::write_atomic;
use crate::kernel::anfis_layout::{pack, AnfisBlock, NO_ANFIS};
use crate::kernel::params::{FlightParams, UNIT_GAINS};
use crate::sim::record::fly_recorded;
use anyhow::{Context, Result};
use serde::Serialize;
use std::path::Path;

/// Training data of the four families, recorded from the PID flight of `cfg`.
pub fn training_data(cfg: &Config) -> [DataSet; 4] {
    let flight = fly_recorded(&FlightParams::pid(cfg), &UNIT_GAINS);
    let gains = cfg.pid.channels();
    let mut sets: [DataSet; 4] = std::array::from_fn(|_| DataSet::new(2));
    for s in flight
        .samples
        .iter()
        .step_by(cfg.anfis.sample_every as usize)
    {
        for c in 0..6 {
            let (e, de) = (s.e[c] as f64, s.de[c] as f64);
            let mut u = gains[c].kp * e + gains[c].kd * de;
            if cfg.anfis.target == TrainTarget::Total {
                u += gains[c].ki * s.integ[c] as f64;
            }
            sets[CHANNEL_FAMILY[c]].push(&[e, de], CHANNEL_SIGN[c] as f64 * u);
        }
    }
    sets
}

/// One trained family.
#[derive(Debug, Clone, Serialize)]
pub struct FamilyReport {
    pub family: &'static str,
    pub samples: usize,
    pub train_rmse: f64,
    pub check_rmse: f64,
    pub best_epoch: usize,
    pub history: Vec<EpochRecord>,
}

/// The four trained ANFIS (xy, z, att, yaw), with the data they learnt
/// (empty when loaded from files).
#[derive(Debug, Clone)]
pub struct Families {
    pub fis: [Fis; 4],
    pub reports: Vec<FamilyReport>,
    pub data: Option<[DataSet; 4]>,
}

impl Families {
    /// Trains the four families on the PID flight (Table 2's defaults from the config).
    pub fn train(cfg: &Config) -> Result<Families> {
        let data = training_data(cfg);
        let opts = TrainOptions {
            epochs: cfg.anfis.epochs as usize,
            error_goal: cfg.anfis.error_goal,
            initial_step: cfg.anfis.initial_step,
            step_rule: cfg.anfis.step_rule,
            ..Default::default()
        };
        let mut fis = Vec::new();
        let mut reports = Vec::new();
        for (f, d) in data.iter().enumerate() {
            let fam = FAMILIES[f];
            let (trn, chk) = d.split(cfg.anfis.split, cfg.anfis.seed.wrapping_add(f as u64));
            let m = cfg.anfis.mfs as usize;
            let names = ["e".to_string(), "de".to_string()];
            let mut init = genfis1(
                &format!("anfis_{fam}"),
                &trn,
                &[m, m],
                MfKind::Gauss,
                &names,
            )
            .with_context(|| format!("family {fam}"))?;
            init.output_name = "u".into();
            let t = train(init, &trn, Some(&chk), &opts)
                .with_context(|| format!("training family {fam}"))?;
            let best = &t.history[t.best_epoch - 1];
            reports.push(FamilyReport {
                family: fam,
                samples: d.len(),
                train_rmse: best.train_rmse,
                check_rmse: best.check_rmse.unwrap_or(f64::NAN),
                best_epoch: t.best_epoch,
                history: t.history.clone(),
            });
            fis.push(t.fis);
        }
        Ok(Families {
            fis: four(fis)?,
            reports,
            data: Some(data),
        })
    }

    /// Packs the four FIS for the kernel.
    pub fn packed(&self) -> Result<[AnfisBlock; 4]> {
        let mut out = [NO_ANFIS; 4];
        for (f, fis) in self.fis.iter().enumerate() {
            out[f] = pack(fis)?;
        }
        Ok(out)
    }

    /// Writes the four FIS (`controllers/{xy,z,att,yaw}.fis` + `.json`),
    /// their training report (`controllers/training.json`) and their
    /// training data when kept (`data/{family}_data.csv`).
    pub fn write_dir(&self, dir: &Path) -> Result<()> {
        let controllers = outdir::folder(dir, outdir::CONTROLLERS)?;
        let data_dir = match self.data {
            Some(_) => Some(outdir::folder(dir, outdir::DATA)?),
            None => None,
        };
        for (f, fis) in self.fis.iter().enumerate() {
            let name = FAMILIES[f];
            fis_file::save(fis, &controllers.join(format!("{name}.fis")))?;
            write_atomic(
                &controllers.join(format!("{name}.json")),
                serde_json::to_string_pretty(fis)?.as_bytes(),
            )?;
            if let (Some(data), Some(data_dir)) = (&self.data, &data_dir) {
                write_atomic(
                    &data_dir.join(format!("{name}_data.csv")),
                    data[f].to_csv(&["e", "de", "u"]).as_bytes(),
                )?;
            }
        }
        write_atomic(
            &controllers.join("training.json"),
            serde_json::to_string_pretty(&self.reports)?.as_bytes(),
        )
    }

    /// Loads `{xy,z,att,yaw}.fis` from a directory written by
    /// `train-controllers` or `tune` (its `controllers/`), or one holding
    /// the four files at its top (an older output, or by hand).
    pub fn load_dir(dir: &Path) -> Result<Families> {
        let mut fis = Vec::new();
        for fam in FAMILIES {
            let path = outdir::find(dir, outdir::CONTROLLERS, &format!("{fam}.fis"));
            fis.push(fis_file::load(&path)?);
        }
        Ok(Families {
            fis: four(fis)?,
            reports: vec![],
            data: None,
        })
    }
}

fn four(fis: Vec<Fis>) -> Result<[Fis; 4]> {
    let n = fis.len();
    fis.try_into()
        .map_err(|_| anyhow::anyhow!("expected 4 controller families, got {n}"))
}
