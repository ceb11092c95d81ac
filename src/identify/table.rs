//! The parameter table both outputs show: each airframe parameter's base
//! value, the identified value and the bootstrap's spread, in physical units.

use super::space::Hypothesis;
use super::Identification;
use crate::config::airframe::MotorCommand;

/// One parameter's row: base, identified, and the bootstrap's spread.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ParamRow {
    pub name: String,
    pub unit: String,
    pub base: f64,
    pub identified: f64,
    /// Whether the search moved it (mass and Jz are given).
    pub fitted: bool,
    pub std: Option<f64>,
    pub q05: Option<f64>,
    pub q95: Option<f64>,
}

/// The physical values of a hypothesis: (name, unit, value, fitted).
fn physical(
    id: &Identification,
    h: &Hypothesis,
    mass: f64,
) -> Vec<(String, &'static str, f64, bool)> {
    let a = &id.space.airframe;
    let (tname, tunit, t) = match a.motor.command {
        MotorCommand::ThrustLinear => ("thrust_max", "N", a.motor.thrust_max.unwrap_or(0.0)),
        _ => ("thrust_coeff", "N·s²", a.motor.thrust_coeff.unwrap_or(0.0)),
    };
    vec![
        ("mass".into(), "kg", mass, false),
        (tname.into(), tunit, t * h.thrust, true),
        (
            "thrust/mass".into(),
            "× base",
            h.thrust * a.mass / mass,
            true,
        ),
        ("Jx".into(), "kg·m²", a.inertia[0] * h.jx, true),
        ("Jy".into(), "kg·m²", a.inertia[1] * h.jy, true),
        ("Jz".into(), "kg·m²", a.inertia[2], false),
        ("yaw_moment".into(), "m", a.yaw_moment * h.yaw_moment, true),
        ("tau_up".into(), "s", a.motor.tau_up * h.motor_tau, true),
        ("tau_down".into(), "s", a.motor.tau_down * h.motor_tau, true),
        (
            "drag_coeff_translational".into(),
            "N·s/m",
            h.drag * mass,
            true,
        ),
        ("delay".into(), "s", h.delay * id.space.dt, true),
        ("gyro_bias_p".into(), "rad/s", h.bias[0], true),
        ("gyro_bias_q".into(), "rad/s", h.bias[1], true),
        ("gyro_bias_r".into(), "rad/s", h.bias[2], true),
    ]
}

fn nearest_rank(sorted: &[f64], q: f64) -> f64 {
    let k = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[k - 1]
}

/// The parameter table.
pub fn rows(id: &Identification) -> Vec<ParamRow> {
    let s = &id.space;
    let base = physical(id, &s.decode(&s.x0), s.airframe.mass);
    let best = physical(id, &s.decode(&id.fit.best), s.mass);
    let refits: Vec<_> = id
        .fit
        .refits
        .iter()
        .map(|x| physical(id, &s.decode(x), s.mass))
        .collect();
    (0..best.len())
        .map(|i| {
            let mut v: Vec<f64> = refits.iter().map(|r| r[i].2).collect();
            v.sort_by(f64::total_cmp);
            let spread = !v.is_empty() && best[i].3;
            let mean = v.iter().sum::<f64>() / v.len().max(1) as f64;
            ParamRow {
                name: best[i].0.clone(),
                unit: best[i].1.into(),
                base: base[i].2,
                identified: best[i].2,
                fitted: best[i].3,
                std: spread.then(|| {
                    (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>()
                        / (v.len() as f64 - 1.0).max(1.0))
                    .sqrt()
                }),
                q05: spread.then(|| nearest_rank(&v, 0.05)),
                q95: spread.then(|| nearest_rank(&v, 0.95)),
            }
        })
        .collect()
}
