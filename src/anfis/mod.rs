//! A general grid-partition first-order Takagi–Sugeno ANFIS (Jang 1993;
//! paper §3.3, eq. 16–21): n inputs, mᵢ membership functions per input,
//! Π mᵢ rules (first input varying slowest, as MATLAB's genfis1), product
//! t-norm, weighted-average defuzzification.
//!
//! Firing strengths are normalised in the log domain — the largest rule's
//! log-strength is subtracted before `exp` — so inputs far outside the
//! training range still give finite outputs (the nearest rules win) instead
//! of 0/0.
//!
//! - [`train`]: genfis1-style initialisation and Jang's hybrid learning.
//! - [`fis_file`]: MATLAB `.fis` export and import.
//! - [`data`]: numeric CSV data sets.
//!
//! A general library: it knows nothing of quadrotors (the flight kernel's
//! packed form is `kernel::anfis_layout`).

pub mod data;
pub mod fis_file;
pub mod train;

use serde::{Deserialize, Serialize};

/// Smallest MF width (σ, or a bell's a) a FIS may have: 1/(2σ²) stays
/// below f32's maximum (3.4e38) with room.
pub const MIN_WIDTH: f64 = 1e-15;
/// Largest magnitude of any parameter (f32 products stay finite).
pub const MAX_PARAMETER: f64 = 1e15;
/// Largest bell slope b (|x|^(2b) stays meaningful in f64).
pub const MAX_BELL_SLOPE: f64 = 1e3;

/// One membership function.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase")]
pub enum Mf {
    /// exp(−(x−c)²/(2σ²)) (eq. 21; MATLAB `gaussmf [sigma c]`).
    Gauss { sigma: f64, c: f64 },
    /// 1/(1+|(x−c)/a|^(2b)) (MATLAB `gbellmf [a b c]`).
    Bell { a: f64, b: f64, c: f64 },
}

impl Mf {
    /// ln μ(x).
    pub fn log_mu(&self, x: f64) -> f64 {
        match *self {
            Mf::Gauss { sigma, c } => {
                let d = (x - c) / sigma;
                -0.5 * d * d
            }
            Mf::Bell { a, b, c } => {
                let z = ((x - c) / a).abs();
                -(z.powf(2.0 * b)).ln_1p()
            }
        }
    }

    /// ∂ ln μ / ∂(parameters), in the order of [`Mf::params`].
    pub fn dlog_mu(&self, x: f64, out: &mut Vec<f64>) {
        match *self {
            Mf::Gauss { sigma, c } => {
                let d = x - c;
                out.push(d * d / (sigma * sigma * sigma));
                out.push(d / (sigma * sigma));
            }
            Mf::Bell { a, b, c } => {
                let z = ((x - c) / a).abs();
                let u = z.powf(2.0 * b);
                let f = u / (1.0 + u);
                out.push(2.0 * b / a * f);
                out.push(if z > 0.0 { -2.0 * z.ln() * f } else { 0.0 });
                out.push(if x != c { 2.0 * b / (x - c) * f } else { 0.0 });
            }
        }
    }

    /// Parameters in MATLAB order (gaussmf [σ c], gbellmf [a b c]).
    pub fn params(&self) -> Vec<f64> {
        match *self {
            Mf::Gauss { sigma, c } => vec![sigma, c],
            Mf::Bell { a, b, c } => vec![a, b, c],
        }
    }

    /// Sets the parameters from MATLAB order, keeping widths and shapes positive.
    pub fn set_params(&mut self, p: &[f64]) {
        const MIN: f64 = 1e-9;
        match self {
            Mf::Gauss { sigma, c } => {
                *sigma = p[0].abs().max(MIN);
                *c = p[1];
            }
            Mf::Bell { a, b, c } => {
                *a = p[0].abs().max(MIN);
                *b = p[1].max(MIN);
                *c = p[2];
            }
        }
    }

    pub fn centre(&self) -> f64 {
        match *self {
            Mf::Gauss { c, .. } | Mf::Bell { c, .. } => c,
        }
    }
}

/// One input: its name, range and membership functions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Input {
    pub name: String,
    pub range: [f64; 2],
    pub mfs: Vec<Mf>,
}

/// A trained (or initial) first-order Sugeno FIS.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Fis {
    pub name: String,
    pub inputs: Vec<Input>,
    pub output_name: String,
    pub output_range: [f64; 2],
    /// Per rule: p₁ … pₙ, r (f = Σ pᵢxᵢ + r).
    pub consequents: Vec<Vec<f64>>,
}

impl Fis {
    pub fn n_inputs(&self) -> usize {
        self.inputs.len()
    }

    /// Π mᵢ, saturating at `usize::MAX` (a file claiming more rules than
    /// memory can hold fails validation instead of overflowing).
    pub fn n_rules(&self) -> usize {
        crate::limits::rule_count(self.inputs.iter().map(|i| i.mfs.len())).unwrap_or(usize::MAX)
    }

    /// MF index of each input for rule `r` (first input slowest).
    pub fn rule_mfs(&self, mut r: usize) -> Vec<usize> {
        let mut idx = vec![0; self.n_inputs()];
        for i in (0..self.n_inputs()).rev() {
            let m = self.inputs[i].mfs.len();
            idx[i] = r % m;
            r /= m;
        }
        idx
    }

    /// Normalised firing strengths w̄ᵣ(x), computed in the log domain.
    pub fn normalised_strengths(&self, x: &[f64]) -> Vec<f64> {
        let logs: Vec<Vec<f64>> = self
            .inputs
            .iter()
            .zip(x)
            .map(|(inp, &xi)| inp.mfs.iter().map(|m| m.log_mu(xi)).collect())
            .collect();
        let mut lw: Vec<f64> = (0..self.n_rules())
            .map(|r| {
                self.rule_mfs(r)
                    .iter()
                    .enumerate()
                    .map(|(i, &j)| logs[i][j])
                    .sum()
            })
            .collect();
        let max = lw.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let mut sum = 0.0;
        for v in lw.iter_mut() {
            *v = (*v - max).exp();
            sum += *v;
        }
        for v in lw.iter_mut() {
            *v /= sum;
        }
        lw
    }

    /// Rule output fᵣ(x).
    pub fn rule_output(&self, r: usize, x: &[f64]) -> f64 {
        let c = &self.consequents[r];
        c[..x.len()]
            .iter()
            .zip(x)
            .map(|(p, xi)| p * xi)
            .sum::<f64>()
            + c[x.len()]
    }

    /// The FIS output at x.
    pub fn eval(&self, x: &[f64]) -> f64 {
        let w = self.normalised_strengths(x);
        w.iter()
            .enumerate()
            .map(|(r, wr)| wr * self.rule_output(r, x))
            .sum()
    }

    /// Root-mean-square error over a data set.
    pub fn rmse(&self, d: &data::DataSet) -> f64 {
        let se: f64 = d.rows().map(|(x, y)| (self.eval(x) - y).powi(2)).sum();
        (se / d.len() as f64).sqrt()
    }

    /// The FIS with scaled inputs and output: x ↦ gu·A(g₁x₁, …, gₙxₙ), as an
    /// ordinary FIS (MF centres cᵢ/gᵢ and widths σᵢ/|gᵢ|, consequents scaled),
    /// so tuned controllers export like any other. Every gᵢ must be non-zero.
    pub fn scaled(&self, input_gains: &[f64], gu: f64) -> anyhow::Result<Fis> {
        if input_gains.len() != self.n_inputs()
            || input_gains.iter().any(|g| *g == 0.0 || !g.is_finite())
        {
            anyhow::bail!("scaling gains must be one finite non-zero number per input");
        }
        let mut f = self.clone();
        for (inp, &g) in f.inputs.iter_mut().zip(input_gains) {
            inp.range = if g > 0.0 {
                [inp.range[0] / g, inp.range[1] / g]
            } else {
                [inp.range[1] / g, inp.range[0] / g]
            };
            for mf in inp.mfs.iter_mut() {
                *mf = match *mf {
                    Mf::Gauss { sigma, c } => Mf::Gauss {
                        sigma: sigma / g.abs(),
                        c: c / g,
                    },
                    Mf::Bell { a, b, c } => Mf::Bell {
                        a: a / g.abs(),
                        b,
                        c: c / g,
                    },
                };
            }
        }
        for c in f.consequents.iter_mut() {
            for (p, g) in c.iter_mut().zip(input_gains) {
                *p *= g * gu;
            }
            let n = input_gains.len();
            c[n] *= gu;
        }
        f.output_range = [f.output_range[0] * gu, f.output_range[1] * gu];
        if gu < 0.0 {
            f.output_range.swap(0, 1);
        }
        Ok(f)
    }

    /// Checks the structure (used after loading a file).
    pub fn validate(&self) -> anyhow::Result<()> {
        if self.inputs.is_empty() {
            anyhow::bail!("FIS {} has no inputs", self.name);
        }
        if let Some(i) = self.inputs.iter().find(|i| i.mfs.is_empty()) {
            anyhow::bail!("FIS input {} has no membership functions", i.name);
        }
        if self.consequents.len() != self.n_rules() {
            anyhow::bail!(
                "FIS {} has {} rules but its grid needs {}",
                self.name,
                self.consequents.len(),
                self.n_rules()
            );
        }
        if let Some(c) = self
            .consequents
            .iter()
            .find(|c| c.len() != self.n_inputs() + 1)
        {
            anyhow::bail!(
                "FIS consequent has {} coefficients, expected {}",
                c.len(),
                self.n_inputs() + 1
            );
        }
        let all = self
            .inputs
            .iter()
            .flat_map(|i| i.mfs.iter().flat_map(|m| m.params()))
            .chain(self.consequents.iter().flatten().cloned());
        if all.into_iter().any(|v| !v.is_finite()) {
            anyhow::bail!("FIS {} has a non-finite parameter", self.name);
        }
        // Parameters the f32 flight kernel can use without overflow: it
        // stores 1/(2σ²) in f32 and multiplies centres and coefficients
        // with signals of order one.
        for inp in &self.inputs {
            for mf in &inp.mfs {
                let (width, what) = match *mf {
                    Mf::Gauss { sigma, .. } => (sigma, "sigma"),
                    Mf::Bell { a, .. } => (a, "a"),
                };
                if width < MIN_WIDTH {
                    anyhow::bail!(
                        "FIS {} input {}: MF width {what} = {width:e} is below {MIN_WIDTH:e} (1/(2σ²) would overflow)",
                        self.name,
                        inp.name
                    );
                }
                if let Mf::Bell { b, .. } = *mf {
                    if b > MAX_BELL_SLOPE {
                        anyhow::bail!(
                            "FIS {} input {}: gbellmf b = {b:e} is above {MAX_BELL_SLOPE:e}",
                            self.name,
                            inp.name
                        );
                    }
                }
            }
        }
        let params = self
            .inputs
            .iter()
            .flat_map(|i| i.mfs.iter().flat_map(|m| m.params()))
            .chain(self.consequents.iter().flatten().cloned());
        if let Some(v) = params.into_iter().find(|v| v.abs() > MAX_PARAMETER) {
            anyhow::bail!(
                "FIS {} has a parameter {v:e} beyond ±{MAX_PARAMETER:e}",
                self.name
            );
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scaled_fis_equals_scaling_the_evaluation() {
        let g = |c, s| Mf::Gauss { sigma: s, c };
        let fis = Fis {
            name: "t".into(),
            inputs: vec![
                Input {
                    name: "a".into(),
                    range: [-1.0, 1.0],
                    mfs: vec![g(-1.0, 0.4), g(0.0, 0.5), g(1.0, 0.3)],
                },
                Input {
                    name: "b".into(),
                    range: [-2.0, 2.0],
                    mfs: vec![g(-2.0, 1.0), g(2.0, 0.7)],
                },
            ],
            output_name: "y".into(),
            output_range: [0.0, 1.0],
            consequents: (0..6)
                .map(|r| vec![0.3 * r as f64, -0.2, 0.1 + r as f64])
                .collect(),
        };
        let s = fis.scaled(&[2.5, 0.4], 1.7).unwrap();
        for i in 0..30 {
            let (a, b) = ((i as f64 * 0.3).sin(), (i as f64 * 0.7).cos() * 2.0);
            let want = 1.7 * fis.eval(&[2.5 * a, 0.4 * b]);
            assert!((s.eval(&[a, b]) - want).abs() < 1e-12 * (1.0 + want.abs()));
        }
    }

    #[test]
    fn far_out_inputs_stay_finite_and_pick_the_nearest_rule() {
        let g = |c| Mf::Gauss { sigma: 0.1, c };
        let fis = Fis {
            name: "t".into(),
            inputs: vec![Input {
                name: "a".into(),
                range: [0.0, 1.0],
                mfs: vec![g(0.0), g(1.0)],
            }],
            output_name: "y".into(),
            output_range: [0.0, 1.0],
            consequents: vec![vec![0.0, -1.0], vec![0.0, 2.0]],
        };
        // exp(−(1e3)²/0.02) underflows to 0 in a naive evaluation; here the nearest rule wins.
        assert_eq!(fis.eval(&[1e3]), 2.0);
        assert_eq!(fis.eval(&[-1e3]), -1.0);
        assert!((fis.eval(&[0.5]) - 0.5).abs() < 1e-12);
    }
}
