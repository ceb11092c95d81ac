//! Drawing an ensemble from `[ensemble]` (docs/design.md §11), on the host.
//!
//! Scenario K of a set is drawn by its own ChaCha8 generator (rand_chacha,
//! whose stream is fixed by its algorithm, unlike `StdRng`'s) keyed by
//! (seed, set, K): a scenario never depends on how many others are drawn,
//! and the held-out set never shares numbers with the training set. Every
//! uniform is built here from 53 bits of `next_u64` (not through a `rand`
//! distribution, whose algorithm may change between versions), and every
//! quantity is drawn in a fixed order whether its range is degenerate or
//! not, so the draw of one quantity never shifts another's.

use super::{Ensemble, Scenario, Split};
use crate::config::ensemble::Range;
use crate::config::Config;
use anyhow::Result;
use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The generator of scenario `k` of `split`.
fn generator(seed: u64, split: Split, k: usize) -> ChaCha8Rng {
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    key[8..16].copy_from_slice(&split.stream().to_le_bytes());
    key[16..24].copy_from_slice(&(k as u64).to_le_bytes());
    key[24..].copy_from_slice(b"quadtune");
    ChaCha8Rng::from_seed(key)
}

struct Draw(ChaCha8Rng);

impl Draw {
    /// Uniform in [0, 1) with 53 random bits.
    fn unit(&mut self) -> f64 {
        (self.0.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    /// Uniform on [lo, hi] (lo itself when the range is a point).
    fn range(&mut self, [lo, hi]: Range) -> f64 {
        let u = self.unit();
        if lo == hi {
            lo
        } else {
            lo + (hi - lo) * u
        }
    }
    /// Uniform on [−a, a].
    fn symmetric(&mut self, a: f64) -> f64 {
        self.range([-a, a])
    }
    /// A horizontal unit vector in a uniformly random direction.
    fn heading(&mut self) -> [f64; 3] {
        let angle = std::f64::consts::TAU * self.unit();
        [angle.cos(), angle.sin(), 0.0]
    }
}

/// Draws scenario `k` of `split` from `cfg.ensemble`, over `cfg`'s own
/// scenario (whatever `[ensemble]` does not draw stays as the config has it).
pub fn draw(cfg: &Config, split: Split, k: usize) -> Scenario {
    let e = &cfg.ensemble;
    let name = match split {
        Split::Training => format!("training-{k:04}"),
        Split::Holdout => format!("holdout-{k:04}"),
        Split::Stress => format!("stress-{k:04}"),
        Split::Pool => format!("pool-{k:04}"),
    };
    let mut s = Scenario::of(cfg, &name, split);
    let mut d = Draw(generator(e.seed, split, k));

    s.truth.mass_scale = d.range(e.mass);
    s.truth.inertia_scale = [d.range(e.inertia), d.range(e.inertia), d.range(e.inertia)];
    s.truth.thrust_coeff_scale = d.range(e.thrust_coeff);
    s.truth.drag_coeff_scale = d.range(e.drag_coeff);
    let tau = d.range(e.motor_tau);
    s.motor_tau = if tau < cfg.sim.dt { 0.0 } else { tau };
    s.drag_coeff_translational = d.range(e.drag_translational);

    let speed = d.range(e.wind_speed);
    let heading = d.heading();
    s.wind.mean = heading.map(|h| speed * h);
    s.wind.gust_amplitude = d.range(e.gust_amplitude);
    s.wind.gust_direction = d.heading();
    s.wind.gust_length = d.range(e.gust_length);
    s.wind.gust_start = d.range(e.gust_start);

    let noise = d.range(e.noise);
    s.noise.sigma = e.noise_sigma.scaled(noise);
    s.noise.seed = d.0.next_u32() as u64;

    let r = &mut s.reference;
    for i in 0..3 {
        r.initial[i] += d.symmetric(e.initial_position);
    }
    for i in 0..2 {
        r.initial_attitude[i] += d.symmetric(e.initial_attitude);
    }
    for i in 0..3 {
        r.initial_velocity[i] += d.symmetric(e.initial_velocity);
    }

    s.payload.delta = d.range(e.payload);
    s.payload.at = d.range(e.payload_at);

    r.x.step = d.range(e.step_x);
    r.y.step = d.range(e.step_y);
    r.z.step = d.range(e.step_z);
    r.psi.step = d.range(e.step_psi);
    let at = d.range(e.step_at);
    for a in [&mut r.x, &mut r.y, &mut r.z, &mut r.psi] {
        a.step_at = at;
    }
    let tau = d.range(e.prefilter_tau);
    let unfiltered = d.unit() < e.unfiltered;
    r.prefilter_tau = if unfiltered { 0.0 } else { tau };
    // Drawn last, so the draws before it are those of earlier versions.
    s.truth.motor_tau_scale = d.range(e.motor_tau_scale);
    s
}

/// Scenarios 0..n of `split` (what `verify --ensemble` and `bench --ensemble` fly).
pub fn first(cfg: &Config, split: Split, n: usize) -> Vec<Scenario> {
    (0..n).map(|k| draw(cfg, split, k)).collect()
}

/// [`ensemble`] when `[ensemble]` is on, else none.
pub fn ensemble_if_on(cfg: &Config) -> Result<Option<Ensemble>> {
    cfg.ensemble.is_on().then(|| ensemble(cfg)).transpose()
}

/// The training and held-out sets `cfg.ensemble` asks for (and the stress
/// set when `ensemble.stress`), each scenario checked by applying it.
pub fn ensemble(cfg: &Config) -> Result<Ensemble> {
    let e = &cfg.ensemble;
    let mut scenarios = first(cfg, Split::Training, e.training);
    scenarios.extend(first(cfg, Split::Holdout, e.holdout));
    if e.stress {
        scenarios.extend(super::stress::stress_set(cfg));
    }
    for s in &scenarios {
        s.apply(cfg).map_err(crate::error::bad_input)?;
    }
    Ok(Ensemble {
        seed: e.seed,
        scenarios,
    })
}
