//! The controllers quadtune flies, tunes and exports: one entry each, and
//! every table, command-line value, results key and export reads its
//! controller's facts here (docs/design.md §3, "adding a cascade").
//!
//! A controller is a cascade (the structure a vehicle runs: the paper's
//! six-channel loop today), what each of its channels flies (the kernel's
//! [`Mode`]), whether a search space tunes it and where a tune output keeps
//! its tuned numbers.

use crate::config::{Cascade, SpaceKind};
use crate::kernel::params::Mode;
use crate::keyed::{keyed, Keyed};

/// Where a tune output keeps a controller's numbers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// Nothing tuned: the config's PID (and `[scaling]` for the ANFIS ones)
    /// with the trained ANFIS.
    Config,
    /// results.json's tuned scaling gains (the paper's swarm).
    Results,
    /// beyond.json's tuned point of the controller's space.
    Spaces,
}

/// What `quadtune export` can write of a controller (`--format`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Export {
    C,
    Json,
    Fis,
    Crazyflie,
    Px4,
}

impl Keyed for Export {
    const WHAT: &'static str = "format";
    const ALL: &'static [Export] = &[
        Export::C,
        Export::Json,
        Export::Fis,
        Export::Crazyflie,
        Export::Px4,
    ];

    fn key(self) -> &'static str {
        match self {
            Export::C => "c",
            Export::Json => "json",
            Export::Fis => "fis",
            Export::Crazyflie => "crazyflie",
            Export::Px4 => "px4",
        }
    }

    fn help(self) -> &'static str {
        match self {
            Export::C => "quadtune_controller.h and .c (C99, no allocation, no libm)",
            Export::Json => {
                "quadtune_controller.json: the parameter block with a version and checksum"
            }
            Export::Fis => "The four ANFIS as MATLAB .fis files, the tuned scaling folded in",
            Export::Crazyflie => {
                "crazyflie_params.yaml (cflib's persistent parameter file) and store_params.py (cflib sets and stores them)"
            }
            Export::Px4 => {
                "px4.params (QGroundControl's parameter file) and px4_params.txt (`param set` lines for the PX4 shell)"
            }
        }
    }
}

keyed!(Export);

/// One controller's entry.
#[derive(Debug)]
pub struct Entry {
    pub controller: Controller,
    /// The command-line and config spelling (`pso-pid`).
    pub key: &'static str,
    /// The name in tables, figures and results.json (`PSO-PID`).
    pub name: &'static str,
    /// One line for `--help`.
    pub help: &'static str,
    pub cascade: Cascade,
    /// What every channel flies.
    pub flies: Mode,
    /// The search space whose points are this controller, if one tunes it.
    pub tuned_in: Option<SpaceKind>,
    /// Where a tune output keeps its numbers.
    pub source: Source,
    /// One of Table 6's four columns (the paper's comparison).
    pub table6: bool,
    pub exports: &'static [Export],
}

/// Every controller, by key: see [`CONTROLLERS`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Controller {
    Pid,
    Anfis,
    AnfisI,
    PsoAnfisI,
    PsoPid,
    PsoAnfis,
    Crazyflie,
    PsoCrazyflie,
    Px4,
    PsoPx4,
}

const WITH_FIS: &[Export] = &[Export::C, Export::Json, Export::Fis];
const WITHOUT_FIS: &[Export] = &[Export::C, Export::Json];

/// The catalogue, in [`Controller`]'s order (Table 6's four first).
pub const CONTROLLERS: [Entry; 10] = [
    Entry {
        controller: Controller::Pid,
        key: "pid",
        name: "PID",
        help: "The paper's PID cascade (Table 4)",
        cascade: Cascade::Paper,
        flies: Mode::Pid,
        tuned_in: None,
        source: Source::Config,
        table6: true,
        exports: WITHOUT_FIS,
    },
    Entry {
        controller: Controller::Anfis,
        key: "anfis",
        name: "ANFIS",
        help: "The trained ANFIS in place of each PID (the config's [scaling], 1 = unscaled)",
        cascade: Cascade::Paper,
        flies: Mode::Anfis,
        tuned_in: None,
        source: Source::Config,
        table6: true,
        exports: WITH_FIS,
    },
    Entry {
        controller: Controller::AnfisI,
        key: "anfis-i",
        name: "ANFIS+I",
        help: "ANFIS plus the PID's integral action (the config's [scaling])",
        cascade: Cascade::Paper,
        flies: Mode::AnfisI,
        tuned_in: None,
        source: Source::Config,
        table6: true,
        exports: WITH_FIS,
    },
    Entry {
        controller: Controller::PsoAnfisI,
        key: "pso-anfis-i",
        name: "PSO-ANFIS+I",
        help: "ANFIS+I with the tuned scaling gains (Ge, Gd, Gu) per family (results.json)",
        cascade: Cascade::Paper,
        flies: Mode::AnfisI,
        tuned_in: Some(SpaceKind::Scaling),
        source: Source::Results,
        table6: true,
        exports: WITH_FIS,
    },
    Entry {
        controller: Controller::PsoPid,
        key: "pso-pid",
        name: "PSO-PID",
        help: "The tuned PID (beyond.json, tune.spaces with \"pid\")",
        cascade: Cascade::Paper,
        flies: Mode::Pid,
        tuned_in: Some(SpaceKind::Pid),
        source: Source::Spaces,
        table6: false,
        exports: WITHOUT_FIS,
    },
    Entry {
        controller: Controller::PsoAnfis,
        key: "pso-anfis",
        name: "PSO-ANFIS",
        help: "The tuned full ANFIS (beyond.json, tune.spaces with \"anfis\")",
        cascade: Cascade::Paper,
        flies: Mode::AnfisI,
        tuned_in: Some(SpaceKind::Anfis),
        source: Source::Spaces,
        table6: false,
        exports: WITH_FIS,
    },
    Entry {
        controller: Controller::Crazyflie,
        key: "crazyflie",
        name: "Crazyflie PID",
        help: "The Crazyflie firmware's PID cascade with its parameters ([crazyflie]: the firmware defaults unless changed)",
        cascade: Cascade::Crazyflie,
        flies: Mode::Pid,
        tuned_in: None,
        source: Source::Config,
        table6: false,
        exports: &[Export::Crazyflie],
    },
    Entry {
        controller: Controller::PsoCrazyflie,
        key: "pso-crazyflie",
        name: "PSO-Crazyflie",
        help: "The Crazyflie cascade with its tuned gains (beyond.json's crazyflie space)",
        cascade: Cascade::Crazyflie,
        flies: Mode::Pid,
        tuned_in: Some(SpaceKind::Crazyflie),
        source: Source::Spaces,
        table6: false,
        exports: &[Export::Crazyflie],
    },
    Entry {
        controller: Controller::Px4,
        key: "px4",
        name: "PX4",
        help: "PX4's multicopter cascade with its parameters ([px4]: PX4's defaults for the airframe unless changed)",
        cascade: Cascade::Px4,
        flies: Mode::Pid,
        tuned_in: None,
        source: Source::Config,
        table6: false,
        exports: &[Export::Px4],
    },
    Entry {
        controller: Controller::PsoPx4,
        key: "pso-px4",
        name: "PSO-PX4",
        help: "PX4's cascade with its tuned gains (beyond.json's px4 space)",
        cascade: Cascade::Px4,
        flies: Mode::Pid,
        tuned_in: Some(SpaceKind::Px4),
        source: Source::Spaces,
        table6: false,
        exports: &[Export::Px4],
    },
];

impl Keyed for Controller {
    const WHAT: &'static str = "controller";
    const ALL: &'static [Controller] = &[
        Controller::Pid,
        Controller::Anfis,
        Controller::AnfisI,
        Controller::PsoAnfisI,
        Controller::PsoPid,
        Controller::PsoAnfis,
        Controller::Crazyflie,
        Controller::PsoCrazyflie,
        Controller::Px4,
        Controller::PsoPx4,
    ];

    fn key(self) -> &'static str {
        self.entry().key
    }

    fn help(self) -> &'static str {
        self.entry().help
    }
}

keyed!(Controller);

impl Controller {
    /// Table 6's four, in its column order.
    pub fn table6() -> impl Iterator<Item = Controller> {
        CONTROLLERS
            .iter()
            .filter(|e| e.table6)
            .map(|e| e.controller)
    }

    /// The controller a cascade flies when none is named: its untuned one.
    pub fn default_for(cascade: Cascade) -> Controller {
        CONTROLLERS
            .iter()
            .find(|e| e.cascade == cascade && e.source == Source::Config)
            .map(|e| e.controller)
            .expect("every cascade has an untuned controller")
    }

    /// The controller a tune makes of this one: itself when tuned, else
    /// the tuned controller of its cascade that flies its mode.
    pub fn tuned_form(self) -> anyhow::Result<Controller> {
        if self.is_tuned() {
            return Ok(self);
        }
        let e = self.entry();
        CONTROLLERS
            .iter()
            .find(|t| t.cascade == e.cascade && t.flies == e.flies && t.tuned_in.is_some())
            .map(|t| t.controller)
            .ok_or_else(|| {
                crate::error::bad(format!("controller {} is tuned in no search space", e.key))
            })
    }

    pub fn entry(self) -> &'static Entry {
        &CONTROLLERS[self as usize]
    }

    pub fn name(self) -> &'static str {
        self.entry().name
    }

    pub fn flies(self) -> Mode {
        self.entry().flies
    }

    /// Whether it flies trained ANFIS (every mode but the PID's).
    pub fn has_anfis(self) -> bool {
        self.flies() != Mode::Pid
    }

    /// Whether its numbers come from a tune output.
    pub fn is_tuned(self) -> bool {
        self.entry().source != Source::Config
    }

    /// The controller a point of `space` is.
    pub fn tuned_in(space: SpaceKind) -> Controller {
        CONTROLLERS
            .iter()
            .find(|e| e.tuned_in == Some(space))
            .map(|e| e.controller)
            .expect("every space tunes one catalogued controller")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_catalogue_is_in_the_enum_s_order_with_unique_keys_and_names() {
        for (i, e) in CONTROLLERS.iter().enumerate() {
            assert_eq!(e.controller as usize, i, "{} out of order", e.key);
            assert_eq!(Controller::ALL[i], e.controller);
            assert_eq!(Controller::from_key(e.key), Ok(e.controller));
            assert!(CONTROLLERS[..i]
                .iter()
                .all(|o| o.key != e.key && o.name != e.name));
            // A tuned controller has a space; an untuned one none.
            assert_eq!(
                e.tuned_in.is_some(),
                e.source != Source::Config,
                "{}",
                e.key
            );
            // Only the ANFIS ones have .fis files.
            assert_eq!(
                e.exports.contains(&Export::Fis),
                e.flies != Mode::Pid,
                "{}",
                e.key
            );
        }
        for s in SpaceKind::ALL {
            assert_eq!(Controller::tuned_in(s).entry().tuned_in, Some(s));
        }
        assert_eq!(
            Controller::table6()
                .map(Controller::name)
                .collect::<Vec<_>>(),
            ["PID", "ANFIS", "ANFIS+I", "PSO-ANFIS+I"]
        );
        assert!(Controller::from_key("nope")
            .unwrap_err()
            .contains("expected: pid, anfis"));
    }
}
