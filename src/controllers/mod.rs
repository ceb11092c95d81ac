//! The controllers (docs/design.md §3), one [`catalogue`] entry each —
//! which kernel mode each flies, with which ANFIS and which scaling gains. [`families`] makes the ANFIS ones: record (e, ė, u)
//! while the PID flies, pool the channels into the four families, train each
//! family's ANFIS with Jang's hybrid learning.

pub mod catalogue;
pub mod families;

pub use catalogue::{Controller, Export, Source, CONTROLLERS};
pub use families::{training_data, Families, FamilyReport};

use crate::config::Config;
use crate::kernel::anfis_layout::NO_ANFIS;
use crate::kernel::params::{FlightParams, Gains, UNIT_GAINS};
use anyhow::Result;

/// Flight constants for `controller` with the trained `families` (ignored for PID).
pub fn flight_params(
    cfg: &Config,
    controller: Controller,
    families: Option<&Families>,
) -> Result<FlightParams> {
    let cascade = controller.entry().cascade;
    if cascade != cfg.controller.cascade {
        return Err(crate::error::bad(format!(
            "controller {controller} belongs to the {} cascade, not [controller] cascade = \"{}\"",
            cascade.key(),
            cfg.controller.cascade.key()
        )));
    }
    cfg.check_cascade().map_err(crate::error::bad_input)?;
    let anfis = match (controller.has_anfis(), families) {
        (false, _) => [NO_ANFIS; 4],
        (true, Some(f)) => f.packed()?,
        (true, None) => anyhow::bail!(
            "controller {} needs trained ANFIS families",
            controller.name()
        ),
    };
    Ok(FlightParams::new(cfg, [controller.flies(); 6], anfis))
}

/// The scaling gains `simulate` flies a controller with: the config's
/// `[scaling]` for the ANFIS ones (1 = unscaled), none for PID.
pub fn config_gains(cfg: &Config, controller: Controller) -> Gains {
    if controller.has_anfis() {
        cfg.scaling.gains()
    } else {
        UNIT_GAINS
    }
}
