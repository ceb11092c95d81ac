//! Search spaces (docs/design.md §12): how a point the optimiser proposes becomes the
//! controller a particle flies.
//!
//! - `scaling` (12 dimensions, the paper's): (Ge, Gd, Gu) per family of
//!   ANFIS+I, each in `[tune] lower..upper`.
//! - `pid` (12): kp, ki, kd per family of the PID cascade, k = k₀·eˣ with
//!   x ∈ [−ln F, ln F] around Table 4's k₀ (F = `space.pid_factor`), so the
//!   sign is kept and the box's centre is Table 4; y's gains follow x's with
//!   Table 4's mirrored sign, θ's follow φ's. A zero k₀ (x and y's ki) stays 0.
//! - `anfis` (172): the 12 scaling gains as in `scaling`, then per family the
//!   6 MF centres (c₀ ± span·range), the 6 MF widths (σ = σ₀·eˣ: always
//!   positive), the 27 consequents p, q, r of the 9 rules (linear around the
//!   trained ones) — 156 numbers, docs/design.md §12's "about 160" — and ki per family
//!   (log scale like `pid`). The trained FIS is the box's centre. Keeping the
//!   scaling gains makes `scaling` a subspace of `anfis`, so the full ANFIS
//!   can always reach what the paper's tuning reaches.
//!
//! `scaling` flies the scenario's controller with per-particle gains; `pid`
//! and `anfis` give each particle its own [`ParticleController`].

use crate::anfis::{Fis, Mf};
use crate::channels::{CHANNEL_FAMILY, FAMILIES, SCALING_GAINS};
use crate::config::{Config, SpaceKind};
use crate::controllers::{flight_params, Controller, Families};
use crate::kernel::anfis_layout::{pack, MFS, RULES};
use crate::kernel::controller::ParticleController;
use crate::kernel::params::{Gains, UNIT_GAINS};
use anyhow::Result;

/// Numbers of one family's FIS in the `anfis` space: 2 inputs × 3 MFs ×
/// (centre, width), then 9 rules × (p, q, r).
pub const FIS_NUMBERS: usize = 2 * MFS * 2 + 3 * RULES;
/// Dimensions of the `anfis` space.
pub const ANFIS_DIMENSIONS: usize = SCALING_GAINS + FAMILIES.len() * FIS_NUMBERS + FAMILIES.len();

/// A search space with its box and its base controller.
#[derive(Debug, Clone)]
pub struct Space {
    pub kind: SpaceKind,
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    /// The controller a point is (PSO-ANFIS+I, PSO-PID, PSO-ANFIS): the
    /// flights are built for its kernel modes.
    pub controller: Controller,
    /// The scenario's controller: what `pid` scales and `anfis` reshapes.
    base: ParticleController,
    /// Table 4's kp, ki, kd per channel (f64).
    pid0: [[f64; 3]; 6],
    /// The trained FIS, the centre of the `anfis` box.
    fis0: Option<[Fis; 4]>,
    /// Per `anfis` FIS number, the scale of its offset from the trained value
    /// (span·range for centres and consequents, ln F for widths).
    fis_scale: Vec<f64>,
    /// Per `crazyflie` coordinate, what it sets and how.
    firmware: Vec<FirmwareCoord>,
}

/// One coordinate of a firmware space (`crazyflie`, `px4`): the
/// `FlightParams::firmware` cells it sets (a tied pair sets two), their
/// firmware names, and its scale.
#[derive(Debug, Clone)]
struct FirmwareCoord {
    /// The parameter's firmware name (the first of a tied pair).
    name: String,
    cells: Vec<(usize, usize)>,
    /// Each cell's firmware name.
    cell_names: Vec<String>,
    scale: FirmwareScale,
}

#[derive(Debug, Clone, Copy)]
enum FirmwareScale {
    /// k₀·eˣ, x ∈ [−ln F, ln F] (x0 = 0).
    Log(f64),
    /// x itself, in [lo, hi] (x0 = the config's value).
    Linear { x0: f64 },
    /// eˣ, x ∈ [ln lo, ln hi] (x0 = ln of the config's value): a PX4 gain
    /// whose metadata range starts above 0.
    Exp { x0: f64 },
}

impl Space {
    /// The paper's space (needs no trained controllers: its particles fly
    /// the scenario's).
    pub fn scaling(cfg: &Config) -> Space {
        Space {
            kind: SpaceKind::Scaling,
            lower: vec![cfg.tune.lower; SCALING_GAINS],
            upper: vec![cfg.tune.upper; SCALING_GAINS],
            controller: Controller::tuned_in(SpaceKind::Scaling),
            base: ParticleController::default(),
            pid0: cfg.pid.channels().map(|g| [g.kp, g.ki, g.kd]),
            fis0: None,
            fis_scale: Vec::new(),
            firmware: Vec::new(),
        }
    }

    /// A firmware cascade's space: its box, the base controller its
    /// points change and its coordinates (no ANFIS, no paper PID).
    fn firmware(
        kind: SpaceKind,
        (lower, upper): (Vec<f64>, Vec<f64>),
        base: ParticleController,
        firmware: Vec<FirmwareCoord>,
    ) -> Space {
        Space {
            kind,
            lower,
            upper,
            controller: Controller::tuned_in(kind),
            base,
            pid0: [[0.0; 3]; 6],
            fis0: None,
            fis_scale: Vec::new(),
            firmware,
        }
    }

    /// The Crazyflie cascade's space around the config's `[crazyflie]`
    /// (the firmware defaults unless changed): every PID's kp, ki, kd, kff
    /// and thrustBase; y follows x and pitch roll when
    /// `space.crazyflie_tied` (33 dimensions; 49 untied). A non-zero gain k
    /// is searched on [k/F, k·F], log scale; a zero one on [0, R·kp];
    /// thrustBase on [thrustMin, 60000] (thrust units).
    pub fn crazyflie(cfg: &Config) -> Result<Space> {
        use crate::config::crazyflie::PIDS;
        let mut cfg = cfg.clone();
        cfg.controller.cascade = crate::config::Cascade::Crazyflie;
        let controller = Controller::tuned_in(SpaceKind::Crazyflie);
        let base = ParticleController::of(&flight_params(&cfg, controller, None)?);
        let sc = &cfg.space;
        let cf = &cfg.crazyflie;
        let followers = ["pos.y", "vel.y", "att.pitch", "rate.pitch"];
        let (mut lower, mut upper, mut firmware) = (Vec::new(), Vec::new(), Vec::new());
        let l = sc.crazyflie_factor.ln();
        for (i, pid) in PIDS.iter().enumerate() {
            if sc.crazyflie_tied && followers.contains(&pid.key) {
                continue;
            }
            let leads = sc.crazyflie_tied && followers.contains(&PIDS[(i + 1) % 12].key);
            let gains = cf.gains(i);
            for (k, name) in pid.gains.iter().enumerate() {
                let mut cells = vec![(i, k)];
                if leads {
                    cells.push((i + 1, k));
                }
                let v = gains[k];
                let scale = if v != 0.0 {
                    lower.push(-l);
                    upper.push(l);
                    FirmwareScale::Log(v)
                } else {
                    lower.push(0.0);
                    upper.push(sc.crazyflie_zero_reach * gains[0].abs());
                    FirmwareScale::Linear { x0: 0.0 }
                };
                let cell_names = cells
                    .iter()
                    .map(|&(r, k)| format!("{}.{}", PIDS[r].group, PIDS[r].gains[k]))
                    .collect();
                firmware.push(FirmwareCoord {
                    name: format!("{}.{name}", pid.group),
                    cells,
                    cell_names,
                    scale,
                });
            }
        }
        let base_thrust = cf.get("posCtlPid", "thrustBase");
        lower.push(cf.get("posCtlPid", "thrustMin"));
        upper.push(60000.0f64.max(base_thrust));
        firmware.push(FirmwareCoord {
            name: "posCtlPid.thrustBase".into(),
            cells: vec![(12, 0)],
            cell_names: vec!["posCtlPid.thrustBase".into()],
            scale: FirmwareScale::Linear { x0: base_thrust },
        });
        Ok(Space::firmware(
            SpaceKind::Crazyflie,
            (lower, upper),
            base,
            firmware,
        ))
    }

    /// PX4's cascade's space around the config's `[px4]` (PX4's defaults
    /// for the airframe unless changed): every gain of
    /// `config::px4::PARAMS` by its PX4 name, in its metadata range (up
    /// to the catalogue's search_max where the metadata has no max), log
    /// scale where the range starts above 0; each pitch gain follows its
    /// roll gain when `space.px4_tied` (20 dimensions; 26 untied); only
    /// the gains of `space.px4_loops` (rate alone: 11 tied, 15 untied).
    pub fn px4(cfg: &Config) -> Result<Space> {
        use crate::config::px4::{loop_of, Role, PARAMS, TIED};
        let mut cfg = cfg.clone();
        cfg.controller.cascade = crate::config::Cascade::Px4;
        let controller = Controller::tuned_in(SpaceKind::Px4);
        let base = ParticleController::of(&flight_params(&cfg, controller, None)?);
        let tied = cfg.space.px4_tied;
        let (mut lower, mut upper, mut firmware) = (Vec::new(), Vec::new(), Vec::new());
        for (i, p) in PARAMS.iter().enumerate() {
            if p.role != Role::Gain || (tied && TIED.iter().any(|(_, f)| *f == p.name)) {
                continue;
            }
            if !cfg.space.px4_loops.iter().any(|l| l == loop_of(p.name)) {
                continue;
            }
            let mut cells = vec![(i / 4, i % 4)];
            let mut cell_names = vec![p.name.to_string()];
            if let Some((_, f)) = TIED.iter().find(|(l, _)| tied && *l == p.name) {
                let j = crate::config::px4::index(f);
                cells.push((j / 4, j % 4));
                cell_names.push(f.to_string());
            }
            let lo = p.min.unwrap_or(0.0);
            let hi = p.max.or(p.search_max).expect("a gain has an upper end");
            let v = cfg.px4.get(p.name);
            let scale = if lo > 0.0 {
                lower.push(lo.ln());
                upper.push(hi.ln());
                FirmwareScale::Exp { x0: v.ln() }
            } else {
                lower.push(lo);
                upper.push(hi);
                FirmwareScale::Linear { x0: v }
            };
            firmware.push(FirmwareCoord {
                name: p.name.to_string(),
                cells,
                cell_names,
                scale,
            });
        }
        Ok(Space::firmware(
            SpaceKind::Px4,
            (lower, upper),
            base,
            firmware,
        ))
    }

    /// The firmware parameters a point of a firmware space sets, by their
    /// firmware names (both of a tied pair), with the f32 values flown.
    pub fn firmware_values(&self, x: &[f64]) -> Vec<(String, f32)> {
        let c = self.firmware_controller(x);
        let mut out = Vec::new();
        for fc in &self.firmware {
            for (&(row, col), name) in fc.cells.iter().zip(&fc.cell_names) {
                out.push((name.clone(), c.firmware[row][col]));
            }
        }
        out
    }

    fn firmware_controller(&self, x: &[f64]) -> ParticleController {
        let mut c = self.base;
        for (fc, &u) in self.firmware.iter().zip(x) {
            let v = match fc.scale {
                FirmwareScale::Log(k0) => k0 * u.exp(),
                FirmwareScale::Linear { .. } => u,
                FirmwareScale::Exp { .. } => u.exp(),
            };
            // thrustBase is a uint16 in the firmware: a whole number.
            let whole = self.kind == SpaceKind::Crazyflie && fc.cells[0].0 == 12;
            let v = if whole { v.round() } else { v };
            for &(row, col) in &fc.cells {
                c.firmware[row][col] = v as f32;
            }
        }
        c
    }

    /// The space `kind` of `cfg`, around its trained `fam` where the space
    /// reshapes ANFIS or the paper's PID (the `crazyflie` space needs none).
    pub fn of(kind: SpaceKind, cfg: &Config, fam: Option<&Families>) -> Result<Space> {
        match (kind, fam) {
            (SpaceKind::Scaling, _) => Ok(Space::scaling(cfg)),
            (SpaceKind::Crazyflie, _) => Space::crazyflie(cfg),
            (SpaceKind::Px4, _) => Space::px4(cfg),
            (_, Some(fam)) => Space::new(kind, cfg, fam),
            (_, None) => anyhow::bail!("the {kind} space needs trained ANFIS families"),
        }
    }

    /// The space `kind` around `cfg`'s PID and the trained `fam`.
    pub fn new(kind: SpaceKind, cfg: &Config, fam: &Families) -> Result<Space> {
        if kind == SpaceKind::Scaling {
            return Ok(Space::scaling(cfg));
        }
        if kind == SpaceKind::Crazyflie {
            return Space::crazyflie(cfg);
        }
        if kind == SpaceKind::Px4 {
            return Space::px4(cfg);
        }
        let controller = Controller::tuned_in(kind);
        let base = ParticleController::of(&flight_params(cfg, controller, Some(fam))?);
        let pid0 = cfg.pid.channels().map(|g| [g.kp, g.ki, g.kd]);
        let sc = &cfg.space;
        let (mut lower, mut upper) = (Vec::new(), Vec::new());
        let mut push = |lo: f64, hi: f64| {
            lower.push(lo);
            upper.push(hi);
        };
        let mut fis_scale = Vec::new();
        match kind {
            SpaceKind::Scaling | SpaceKind::Crazyflie | SpaceKind::Px4 => {
                unreachable!("built on their own")
            }
            SpaceKind::Pid => {
                let l = sc.pid_factor.ln();
                (0..SCALING_GAINS).for_each(|_| push(-l, l));
            }
            SpaceKind::Anfis => {
                (0..SCALING_GAINS).for_each(|_| push(cfg.tune.lower, cfg.tune.upper));
                for fis in &fam.fis {
                    fis_scale.extend(fis_scales(fis, sc));
                }
                // Every FIS number is searched as its offset from the trained
                // value in units of its scale: the box is [−1, 1].
                fis_scale.iter().for_each(|_| push(-1.0, 1.0));
                let l = sc.ki_factor.ln();
                (0..FAMILIES.len()).for_each(|_| push(-l, l));
            }
        }
        Ok(Space {
            kind,
            lower,
            upper,
            controller,
            base,
            pid0,
            fis0: (kind == SpaceKind::Anfis).then(|| fam.fis.clone()),
            fis_scale,
            firmware: Vec::new(),
        })
    }

    pub fn dim(&self) -> usize {
        self.lower.len()
    }

    /// The paper's controller in this space's coordinates: the unscaled
    /// ANFIS+I (every gain 1) for `scaling`, Table 4 (every ln-factor 0) for
    /// `pid`, the trained ANFIS+I (gains 1, offsets 0) for `anfis`.
    pub fn x0(&self) -> Vec<f64> {
        (0..self.dim())
            .map(|d| match self.kind {
                SpaceKind::Crazyflie | SpaceKind::Px4 => match self.firmware[d].scale {
                    FirmwareScale::Log(_) => 0.0,
                    FirmwareScale::Linear { x0 } | FirmwareScale::Exp { x0 } => x0,
                },
                SpaceKind::Pid => 0.0,
                SpaceKind::Anfis if d >= SCALING_GAINS => 0.0,
                _ => 1.0,
            })
            .collect()
    }

    /// One name per coordinate, `"<family>.<name>"`: `xy.ge`, `xy.gd`,
    /// `xy.gu`, … (scaling); `xy.kp`, `xy.ki`, `xy.kd`, … (pid); for
    /// `anfis` the gains, then per family `xy.e.mf1.c`, `xy.e.mf1.sigma`, …,
    /// `xy.de.mf3.sigma`, `xy.rule1.p`, `.q`, `.r`, …, then `xy.ki`, ….
    pub fn names(&self) -> Vec<String> {
        let per_family = |suffixes: &[&str]| -> Vec<String> {
            FAMILIES
                .iter()
                .flat_map(|f| suffixes.iter().map(move |s| format!("{f}.{s}")))
                .collect()
        };
        match self.kind {
            SpaceKind::Scaling => per_family(&["ge", "gd", "gu"]),
            SpaceKind::Pid => per_family(&["kp", "ki", "kd"]),
            SpaceKind::Anfis => {
                let mut out = per_family(&["ge", "gd", "gu"]);
                for f in FAMILIES {
                    for input in ["e", "de"] {
                        for m in 1..=MFS {
                            out.push(format!("{f}.{input}.mf{m}.c"));
                            out.push(format!("{f}.{input}.mf{m}.sigma"));
                        }
                    }
                    for r in 1..=RULES {
                        for k in ["p", "q", "r"] {
                            out.push(format!("{f}.rule{r}.{k}"));
                        }
                    }
                }
                out.extend(per_family(&["ki"]));
                out
            }
            SpaceKind::Crazyflie | SpaceKind::Px4 => {
                self.firmware.iter().map(|f| f.name.clone()).collect()
            }
        }
    }

    /// Per coordinate, whether it cannot change any flight: a gain that
    /// multiplies a Table 4 zero (x and y's ki, so `pid`'s and `anfis`'s
    /// `xy.ki`), or an `anfis` offset whose scale is 0.
    pub fn inert(&self) -> Vec<bool> {
        let zero_family = |f: usize, k: usize| {
            (0..6)
                .filter(|&ch| CHANNEL_FAMILY[ch] == f)
                .all(|ch| self.pid0[ch][k] == 0.0)
        };
        match self.kind {
            SpaceKind::Scaling => vec![false; self.dim()],
            SpaceKind::Crazyflie | SpaceKind::Px4 => vec![false; self.dim()],
            SpaceKind::Pid => (0..self.dim()).map(|d| zero_family(d / 3, d % 3)).collect(),
            SpaceKind::Anfis => {
                let mut out = vec![false; SCALING_GAINS];
                out.extend(self.fis_scale.iter().map(|s| *s == 0.0));
                out.extend((0..FAMILIES.len()).map(|f| zero_family(f, 1)));
                out
            }
        }
    }

    /// "scaling (12 dimensions)": names the space in checkpoints and logs.
    pub fn describe(&self) -> String {
        format!("{} ({} dimensions)", self.kind, self.dim())
    }

    /// The gains and (for `pid`, `anfis`) the controller a point flies.
    pub fn controller(&self, x: &[f64]) -> Result<(Gains, Option<ParticleController>)> {
        match self.kind {
            SpaceKind::Scaling => Ok((gains(x), None)),
            SpaceKind::Crazyflie | SpaceKind::Px4 => {
                Ok((UNIT_GAINS, Some(self.firmware_controller(x))))
            }
            SpaceKind::Pid => {
                let mut c = self.base;
                self.set_pid(&mut c, x);
                Ok((UNIT_GAINS, Some(c)))
            }
            SpaceKind::Anfis => {
                let mut c = self.base;
                for (f, fis) in self.fis(x).iter().enumerate() {
                    c.anfis[f] = pack(fis)?;
                }
                self.set_pid(&mut c, x);
                Ok((gains(x), Some(c)))
            }
        }
    }

    /// The gains of every point and, for `pid` and `anfis`, their
    /// controllers (one per point; empty for `scaling`): a backend batch.
    pub fn flown(&self, points: &[Vec<f64>]) -> Result<(Vec<Gains>, Vec<ParticleController>)> {
        let mut gains = Vec::with_capacity(points.len());
        let mut controllers = Vec::new();
        for p in points {
            let (g, c) = self.controller(p)?;
            gains.push(g);
            controllers.extend(c);
        }
        Ok((gains, controllers))
    }

    /// `n` points uniform in the box (counter-based on (seed, point,
    /// dimension)); every tenth, from the fourth, at the box's corners.
    pub fn random_points(&self, n: usize, seed: u64) -> Vec<Vec<f64>> {
        (0..n)
            .map(|i| {
                (0..self.dim())
                    .map(|d| {
                        let u = crate::rng::uniform(seed, 78, 0, i as u64, d as u64);
                        let u = match i % 10 {
                            3 => (u >= 0.5) as u8 as f64,
                            _ => u,
                        };
                        self.lower[d] + u * (self.upper[d] - self.lower[d])
                    })
                    .collect()
            })
            .collect()
    }

    /// The four FIS of an `anfis` point (unscaled: the scaling gains are
    /// the point's first 12 numbers). The trained FIS for other spaces.
    pub fn fis(&self, x: &[f64]) -> Vec<Fis> {
        let Some(fis0) = &self.fis0 else {
            return Vec::new();
        };
        fis0.iter()
            .enumerate()
            .map(|(f, fis)| {
                let at = SCALING_GAINS + f * FIS_NUMBERS;
                let u = &x[at..at + FIS_NUMBERS];
                let s = &self.fis_scale[f * FIS_NUMBERS..(f + 1) * FIS_NUMBERS];
                let mut out = fis.clone();
                out.name = format!("{}_tuned", fis.name);
                let mut k = 0;
                for inp in out.inputs.iter_mut() {
                    for mf in inp.mfs.iter_mut() {
                        if let Mf::Gauss { sigma, c } = mf {
                            *c += u[k] * s[k];
                            *sigma *= (u[k + 1] * s[k + 1]).exp();
                        }
                        k += 2;
                    }
                }
                for rule in out.consequents.iter_mut() {
                    for v in rule.iter_mut().take(3) {
                        *v += u[k] * s[k];
                        k += 1;
                    }
                }
                out
            })
            .collect()
    }

    /// Writes the point's kp, ki, kd into the controller (the kernel's f32).
    fn set_pid(&self, c: &mut ParticleController, x: &[f64]) {
        for (row, g) in c.pid.iter_mut().zip(self.pid_gains(x)) {
            for (v, k) in row.iter_mut().zip(g) {
                *v = k as f32;
            }
        }
    }

    /// kp, ki, kd per channel of a point: `pid` tunes all three, `anfis` ki;
    /// the rest are Table 4's.
    pub fn pid_gains(&self, x: &[f64]) -> [[f64; 3]; 6] {
        std::array::from_fn(|ch| {
            std::array::from_fn(|k| match self.kind {
                SpaceKind::Pid => self.pid0[ch][k] * x[3 * CHANNEL_FAMILY[ch] + k].exp(),
                SpaceKind::Anfis if k == 1 => {
                    let ki = &x[SCALING_GAINS + FAMILIES.len() * FIS_NUMBERS..];
                    self.pid0[ch][1] * ki[CHANNEL_FAMILY[ch]].exp()
                }
                _ => self.pid0[ch][k],
            })
        })
    }
}

fn gains(x: &[f64]) -> Gains {
    std::array::from_fn(|i| x[i] as f32)
}

/// The scale of each number of `fis`, in `anfis`-space order: per input,
/// per MF, centre (span × the input's range) and width (ln F); then per rule
/// p, q (span × the family's largest |p|, |q|) and r (span × the output
/// scale |p|·range(e) + |q|·range(ė)).
fn fis_scales(fis: &Fis, sc: &crate::config::SpaceConfig) -> Vec<f64> {
    let mut out = Vec::with_capacity(FIS_NUMBERS);
    for inp in &fis.inputs {
        let range = inp.range[1] - inp.range[0];
        for _ in &inp.mfs {
            out.extend([sc.centre_span * range, sc.width_factor.ln()]);
        }
    }
    let max_abs = |k: usize| {
        fis.consequents
            .iter()
            .map(|r| r[k].abs())
            .fold(0.0f64, f64::max)
    };
    let (p, q) = (max_abs(0), max_abs(1));
    let range = |i: usize| fis.inputs[i].range[1] - fis.inputs[i].range[0];
    let r_scale = p * range(0) + q * range(1);
    for _ in &fis.consequents {
        out.extend([p, q, r_scale].map(|v| sc.consequent_span * v));
    }
    out
}
