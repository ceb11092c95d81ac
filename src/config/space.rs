//! What is searched (docs/design.md §12): the search spaces,
//! `[space]` (the bounds of the `pid` and `anfis` spaces) and `[study]` (the
//! fair comparison of spaces × optimisers at equal budget).

use super::OptimizerKind;
use crate::keyed::{keyed, Keyed};
use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};

/// What a swarm searches (docs/design.md §12).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SpaceKind {
    /// The paper's: (Ge, Gd, Gu) per family of ANFIS+I, in `[tune] lower..upper`.
    Scaling,
    /// kp, ki, kd per family of the PID cascade, on a log scale around Table 4.
    Pid,
    /// The four ANFIS themselves: every MF centre and width and every rule
    /// consequent, plus the scaling gains and ki per family.
    Anfis,
    /// The Crazyflie cascade's gains by firmware name (kp, ki, kd, kff of
    /// its twelve PIDs, roll and pitch tied and x and y, and thrustBase).
    Crazyflie,
    /// PX4's cascade's gains by PX4 name (position and velocity, attitude,
    /// rate P, I, D, FF, K), in PX4's metadata ranges.
    Px4,
}

impl SpaceKind {
    pub const ALL: [SpaceKind; 5] = [
        SpaceKind::Scaling,
        SpaceKind::Pid,
        SpaceKind::Anfis,
        SpaceKind::Crazyflie,
        SpaceKind::Px4,
    ];
    /// The paper cascade's spaces.
    pub const PAPER: [SpaceKind; 3] = [SpaceKind::Scaling, SpaceKind::Pid, SpaceKind::Anfis];

    /// The cascade whose controllers its points are.
    pub fn cascade(self) -> super::Cascade {
        match self {
            SpaceKind::Crazyflie => super::Cascade::Crazyflie,
            SpaceKind::Px4 => super::Cascade::Px4,
            _ => super::Cascade::Paper,
        }
    }
}

impl Keyed for SpaceKind {
    const WHAT: &'static str = "space";
    const ALL: &'static [SpaceKind] = &SpaceKind::ALL;

    /// The config and command-line spelling.
    fn key(self) -> &'static str {
        match self {
            SpaceKind::Scaling => "scaling",
            SpaceKind::Pid => "pid",
            SpaceKind::Anfis => "anfis",
            SpaceKind::Crazyflie => "crazyflie",
            SpaceKind::Px4 => "px4",
        }
    }

    fn help(self) -> &'static str {
        match self {
            SpaceKind::Scaling => "The paper's: (Ge, Gd, Gu) per family of ANFIS+I, in [tune] lower..upper",
            SpaceKind::Pid => "kp, ki, kd per family of the PID cascade, on a log scale around Table 4",
            SpaceKind::Anfis => "The four ANFIS themselves: every MF centre and width and every rule consequent, the scaling gains and ki per family",
            SpaceKind::Crazyflie => "The Crazyflie cascade's gains by firmware name (kp, ki, kd, kff per PID; roll/pitch and x/y tied unless space.crazyflie_tied = false) and thrustBase",
            SpaceKind::Px4 => "PX4's cascade's gains by PX4 name (MPC_* position and velocity, MC_* attitude and rate P/I/D/FF/K) in PX4's metadata ranges; pitch tied to roll unless space.px4_tied = false",
        }
    }
}

keyed!(SpaceKind);

/// Bounds of the `pid` and `anfis` spaces, around the paper's controllers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpaceConfig {
    /// `pid`: each Table 4 gain k is searched on [k/F, k·F], log scale, its
    /// sign kept; a gain Table 4 has at zero stays zero (default 25: the
    /// reach of the scaling space, whose Ge·Gu spans [0.01, 25]).
    pub pid_factor: f64,
    /// `anfis`: each MF centre within ± this × its input's range (default 0.5).
    pub centre_span: f64,
    /// `anfis`: each MF σ on [σ/F, σ·F], log scale, so it stays positive (default 3).
    pub width_factor: f64,
    /// `anfis`: each rule's p (q) within ± this × the family's largest |p|
    /// (|q|), and r within ± this × the output scale |p|·range(e) + |q|·range(ė)
    /// (default 1).
    pub consequent_span: f64,
    /// `anfis`: ki per family on [ki/F, ki·F], log scale (default 25).
    pub ki_factor: f64,
    /// `crazyflie`: each gain k the config gives as non-zero on [k/F, k·F],
    /// log scale, sign kept (default 4).
    #[serde(
        default = "crazyflie_factor",
        skip_serializing_if = "is_crazyflie_factor"
    )]
    pub crazyflie_factor: f64,
    /// `crazyflie`: a gain that is 0 (the velocity and position kd, the
    /// position x, y ki, every kff) on [0, R·kp], kp its PID's (default 0.25).
    #[serde(
        default = "crazyflie_reach",
        skip_serializing_if = "is_crazyflie_reach"
    )]
    pub crazyflie_zero_reach: f64,
    /// `crazyflie`: roll and pitch tuned as one, and x and y (default true;
    /// false tunes each on its own).
    #[serde(default = "yes", skip_serializing_if = "is_yes")]
    pub crazyflie_tied: bool,
    /// `px4`: each pitch gain follows its roll gain (default true; false
    /// tunes each on its own).
    #[serde(default = "yes", skip_serializing_if = "is_yes")]
    pub px4_tied: bool,
    /// `px4`: the loops whose gains are tuned (default every one:
    /// position, velocity, attitude, rate); the others stay at the
    /// config's `[px4]`. `["rate"]` is the scope of PX4's autotune.
    #[serde(default = "every_px4_loop", skip_serializing_if = "is_every_px4_loop")]
    pub px4_loops: Vec<String>,
}

fn every_px4_loop() -> Vec<String> {
    crate::config::px4::LOOPS
        .iter()
        .map(|l| l.to_string())
        .collect()
}
fn is_every_px4_loop(v: &[String]) -> bool {
    v == every_px4_loop()
}

// Written only when changed: a config.toml (and a checkpoint's fingerprint)
// of a run that does not tune the Crazyflie is what it was before.
fn crazyflie_factor() -> f64 {
    4.0
}
fn is_crazyflie_factor(v: &f64) -> bool {
    *v == crazyflie_factor()
}
fn crazyflie_reach() -> f64 {
    0.25
}
fn is_crazyflie_reach(v: &f64) -> bool {
    *v == crazyflie_reach()
}
fn yes() -> bool {
    true
}
fn is_yes(v: &bool) -> bool {
    *v
}

impl Default for SpaceConfig {
    fn default() -> Self {
        SpaceConfig {
            pid_factor: 25.0,
            centre_span: 0.5,
            width_factor: 3.0,
            consequent_span: 1.0,
            ki_factor: 25.0,
            crazyflie_factor: crazyflie_factor(),
            crazyflie_zero_reach: crazyflie_reach(),
            crazyflie_tied: true,
            px4_tied: true,
            px4_loops: every_px4_loop(),
        }
    }
}

impl SpaceConfig {
    pub fn validate(&self) -> Result<()> {
        let loops = crate::config::px4::LOOPS;
        if self.px4_loops.is_empty() {
            bail!("space.px4_loops: name at least one of {}", loops.join(", "));
        }
        if let Some(l) = self.px4_loops.iter().find(|l| !loops.contains(&l.as_str())) {
            bail!(
                "space.px4_loops: unknown loop '{l}' (expected: {})",
                loops.join(", ")
            );
        }
        for (name, v) in [
            ("space.pid_factor", self.pid_factor),
            ("space.width_factor", self.width_factor),
            ("space.ki_factor", self.ki_factor),
            ("space.crazyflie_factor", self.crazyflie_factor),
        ] {
            if !(v.is_finite() && v >= 1.0) {
                bail!("{name} must be a finite number of at least 1, got {v}");
            }
        }
        for (name, v) in [
            ("space.centre_span", self.centre_span),
            ("space.consequent_span", self.consequent_span),
            ("space.crazyflie_zero_reach", self.crazyflie_zero_reach),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                bail!("{name} must be a finite non-negative number, got {v}");
            }
        }
        Ok(())
    }
}

/// `quadtune study`: every space × optimiser, `seeds` seeds each, the same
/// flights for all (docs/design.md §12's fair comparison).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyConfig {
    pub spaces: Vec<SpaceKind>,
    pub optimizers: Vec<OptimizerKind>,
    /// Seeds per combination: `seed`, `seed + 1`, … (default 5).
    pub seeds: usize,
    pub seed: u64,
    /// Budget of every run in flights per tuning scenario (default 2500: the
    /// paper's 500 particles × 5 iterations). PSO keeps `pso.particles` and
    /// flies ⌊flights / particles⌋ iterations; CMA-ES ⌊flights / λ⌋ generations.
    pub flights: usize,
}

impl Default for StudyConfig {
    fn default() -> Self {
        StudyConfig {
            spaces: SpaceKind::PAPER.to_vec(),
            optimizers: OptimizerKind::ALL.to_vec(),
            seeds: 5,
            seed: 2020,
            flights: 2500,
        }
    }
}

impl StudyConfig {
    pub fn validate(&self) -> Result<()> {
        if self.spaces.is_empty() || self.optimizers.is_empty() {
            bail!("study.spaces and study.optimizers must each list at least one");
        }
        if has_duplicates(&self.spaces) || has_duplicates(&self.optimizers) {
            bail!("study.spaces and study.optimizers must not repeat an entry");
        }
        if self.seeds == 0 {
            bail!("study.seeds must be at least 1");
        }
        if self.flights == 0 {
            bail!("study.flights must be at least 1");
        }
        Ok(())
    }
}

pub(crate) fn has_duplicates<T: PartialEq>(v: &[T]) -> bool {
    v.iter().enumerate().any(|(i, a)| v[..i].contains(a))
}
