//! The paper's four controllers (docs/design.md §3): PID, ANFIS, ANFIS+I and
//! PSO-ANFIS+I — which kernel [`Mode`] each flies, with which ANFIS and
//! which scaling gains. [`families`] makes the ANFIS ones: record (e, ė, u)
//! while the PID flies, pool the channels into the four families, train each
//! family's ANFIS with Jang's hybrid learning.

pub mod families;

pub use families::{training_data, Families, FamilyReport};

use crate::config::Config;
use crate::kernel::anfis_layout::NO_ANFIS;
use crate::kernel::params::{FlightParams, Gains, Mode, UNIT_GAINS};
use anyhow::Result;
use serde::Serialize;

/// The four compared controllers (Table 6's columns).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, clap::ValueEnum, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Controller {
    /// The paper's PID cascade (Table 4).
    Pid,
    /// The trained ANFIS in place of each PID.
    Anfis,
    /// ANFIS plus the PID's integral action.
    AnfisI,
    /// ANFIS+I with tuned (Ge, Gd, Gu) per family.
    PsoAnfisI,
}

impl Controller {
    pub const ALL: [Controller; 4] = [
        Controller::Pid,
        Controller::Anfis,
        Controller::AnfisI,
        Controller::PsoAnfisI,
    ];

    /// The paper's name (results.json and table keys).
    pub fn name(self) -> &'static str {
        match self {
            Controller::Pid => "PID",
            Controller::Anfis => "ANFIS",
            Controller::AnfisI => "ANFIS+I",
            Controller::PsoAnfisI => "PSO-ANFIS+I",
        }
    }

    /// The command-line spelling.
    pub fn key(self) -> &'static str {
        match self {
            Controller::Pid => "pid",
            Controller::Anfis => "anfis",
            Controller::AnfisI => "anfis-i",
            Controller::PsoAnfisI => "pso-anfis-i",
        }
    }

    fn mode(self) -> Mode {
        match self {
            Controller::Pid => Mode::Pid,
            Controller::Anfis => Mode::Anfis,
            Controller::AnfisI | Controller::PsoAnfisI => Mode::AnfisI,
        }
    }
}

/// Flight constants for `controller` with the trained `families` (ignored for PID).
pub fn flight_params(
    cfg: &Config,
    controller: Controller,
    families: Option<&Families>,
) -> Result<FlightParams> {
    let anfis = match (controller, families) {
        (Controller::Pid, _) => [NO_ANFIS; 4],
        (_, Some(f)) => f.packed()?,
        (_, None) => anyhow::bail!(
            "controller {} needs trained ANFIS families",
            controller.name()
        ),
    };
    Ok(FlightParams::new(cfg, [controller.mode(); 6], anfis))
}

/// The scaling gains `simulate` flies a controller with: the config's
/// `[scaling]` for the ANFIS ones (1 = unscaled), none for PID.
pub fn config_gains(cfg: &Config, controller: Controller) -> Gains {
    match controller {
        Controller::Pid => UNIT_GAINS,
        _ => cfg.scaling.gains(),
    }
}
