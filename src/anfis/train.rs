//! genfis1-style initialisation and Jang's hybrid learning (Jang 1993;
//! docs/design.md §4): each epoch solves the consequents by least squares (f64, SVD
//! with a relative cut-off, so ill-conditioned data gives the minimum-norm
//! solution instead of noise), then takes one normalised gradient step on the
//! premise parameters, with MATLAB's step-size rule. The FIS returned is the
//! one with the lowest checking error (training error when no checking set).

use super::data::DataSet;
use super::{Fis, Input, Mf};
use anyhow::{bail, Result};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// Which membership function genfis1 lays out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum MfKind {
    Gauss,
    Bell,
}

/// Training options; defaults are the paper's Table 2 and MATLAB's anfis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainOptions {
    pub epochs: usize,
    /// Stop when the training RMSE reaches this.
    pub error_goal: f64,
    pub initial_step: f64,
    /// ×1.1 after four consecutive error decreases.
    pub step_increase: f64,
    /// ×0.9 after two consecutive up–down alternations.
    pub step_decrease: f64,
    /// Which step-size rule (default MATLAB's).
    pub step_rule: StepRule,
}

impl Default for TrainOptions {
    fn default() -> Self {
        TrainOptions {
            epochs: 20,
            error_goal: 0.0,
            initial_step: 0.01,
            step_increase: 1.1,
            step_decrease: 0.9,
            step_rule: StepRule::Matlab,
        }
    }
}

/// How the premise step size changes with the training error.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum StepRule {
    /// MathWorks' rule exactly (see [`StepSchedule`]).
    Matlab,
    /// quadtune 0.1's looser reading: looks at the last five errors every
    /// epoch, shrinks on an alternation in either order, and never waits
    /// after a change. Kept so that the paper's default run gives the
    /// results it gave before MATLAB's rule was implemented.
    Legacy,
}

/// One epoch of training.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpochRecord {
    pub epoch: usize,
    pub train_rmse: f64,
    pub check_rmse: Option<f64>,
    pub step_size: f64,
}

#[derive(Debug, Clone)]
pub struct Trained {
    /// The FIS with the lowest checking (or training) error.
    pub fis: Fis,
    pub best_epoch: usize,
    pub history: Vec<EpochRecord>,
}

/// Initial FIS like MATLAB's genfis1: `mfs` MFs per input, centres evenly
/// spaced over each input's data range, equal widths with neighbours crossing
/// at 0.5, consequents zero.
pub fn genfis1(
    name: &str,
    data: &DataSet,
    mfs: &[usize],
    kind: MfKind,
    names: &[String],
) -> Result<Fis> {
    if mfs.len() != data.n_inputs {
        bail!("{} MF counts given for {} inputs", mfs.len(), data.n_inputs);
    }
    crate::limits::admit_anfis("MFs per input", mfs, data.len())?;
    let mut inputs = Vec::new();
    for (i, &m) in mfs.iter().enumerate() {
        if m < 1 {
            bail!("input {} needs at least one membership function", i + 1);
        }
        let [lo, hi] = data.input_range(i);
        if !(hi > lo) {
            bail!(
                "input {} is constant over the training data ({lo}); it cannot be partitioned",
                i + 1
            );
        }
        let step = if m > 1 {
            (hi - lo) / (m - 1) as f64
        } else {
            hi - lo
        };
        let mfs = (0..m)
            .map(|j| {
                let c = if m > 1 {
                    lo + step * j as f64
                } else {
                    0.5 * (lo + hi)
                };
                match kind {
                    // exp(−(δ/2)²/(2σ²)) = 1/2 at the midpoint between centres.
                    MfKind::Gauss => Mf::Gauss {
                        sigma: step / 2.0 / (2.0 * 2f64.ln()).sqrt(),
                        c,
                    },
                    MfKind::Bell => Mf::Bell {
                        a: step / 2.0,
                        b: 2.0,
                        c,
                    },
                }
            })
            .collect();
        let name = names
            .get(i)
            .cloned()
            .unwrap_or_else(|| format!("input{}", i + 1));
        inputs.push(Input {
            name,
            range: [lo, hi],
            mfs,
        });
    }
    let rules: usize = mfs.iter().product();
    Ok(Fis {
        name: name.to_string(),
        inputs,
        output_name: "output".into(),
        output_range: data.output_range(),
        consequents: vec![vec![0.0; data.n_inputs + 1]; rules],
    })
}

fn check_data(fis: &Fis, d: &DataSet, what: &str) -> Result<()> {
    if d.n_inputs != fis.n_inputs() {
        bail!(
            "{what} data has {} inputs but the FIS has {}",
            d.n_inputs,
            fis.n_inputs()
        );
    }
    Ok(())
}

/// Least-squares consequents for the current premises.
fn solve_consequents(fis: &mut Fis, d: &DataSet) -> Result<()> {
    let n = fis.n_inputs();
    let rules = fis.n_rules();
    let cols = rules * (n + 1);
    let mut a = DMatrix::<f64>::zeros(d.len(), cols);
    for (k, (x, _)) in d.rows().enumerate() {
        let w = fis.normalised_strengths(x);
        for r in 0..rules {
            for i in 0..n {
                a[(k, r * (n + 1) + i)] = w[r] * x[i];
            }
            a[(k, r * (n + 1) + n)] = w[r];
        }
    }
    let b = DVector::from_column_slice(&d.y);
    let svd = a.svd(true, true);
    let smax = svd.singular_values.max();
    let eps = smax * 1e-12 * (d.len().max(cols) as f64);
    let theta = svd
        .solve(&b, eps)
        .map_err(|e| anyhow::anyhow!("least squares failed: {e}"))?;
    for r in 0..rules {
        fis.consequents[r] = theta.as_slice()[r * (n + 1)..(r + 1) * (n + 1)].to_vec();
    }
    Ok(())
}

/// ∂E/∂(premise parameters), E = Σ (o − y)², in MF order.
fn premise_gradient(fis: &Fis, d: &DataSet) -> Vec<f64> {
    let rules = fis.n_rules();
    let table: Vec<Vec<usize>> = (0..rules).map(|r| fis.rule_mfs(r)).collect();
    let offsets: Vec<Vec<usize>> = {
        let mut off = 0;
        fis.inputs
            .iter()
            .map(|inp| {
                inp.mfs
                    .iter()
                    .map(|m| {
                        let o = off;
                        off += m.params().len();
                        o
                    })
                    .collect()
            })
            .collect()
    };
    let total: usize = fis
        .inputs
        .iter()
        .flat_map(|i| i.mfs.iter())
        .map(|m| m.params().len())
        .sum();
    let mut grad = vec![0.0; total];
    let mut dl = Vec::with_capacity(3);
    for (x, y) in d.rows() {
        let w = fis.normalised_strengths(x);
        let f: Vec<f64> = (0..rules).map(|r| fis.rule_output(r, x)).collect();
        let o: f64 = w.iter().zip(&f).map(|(a, b)| a * b).sum();
        let de_do = 2.0 * (o - y);
        for (i, inp) in fis.inputs.iter().enumerate() {
            for (j, mf) in inp.mfs.iter().enumerate() {
                // ∂o/∂ln μᵢⱼ = Σ_{rules using it} w̄ᵣ (fᵣ − o)
                let g: f64 = (0..rules)
                    .filter(|&r| table[r][i] == j)
                    .map(|r| w[r] * (f[r] - o))
                    .sum();
                dl.clear();
                mf.dlog_mu(x[i], &mut dl);
                for (p, v) in dl.iter().enumerate() {
                    grad[offsets[i][j] + p] += de_do * g * v;
                }
            }
        }
    }
    grad
}

fn premise_params(fis: &Fis) -> Vec<f64> {
    fis.inputs
        .iter()
        .flat_map(|i| i.mfs.iter().flat_map(|m| m.params()))
        .collect()
}

fn set_premise_params(fis: &mut Fis, p: &[f64]) {
    let mut k = 0;
    for inp in fis.inputs.iter_mut() {
        for mf in inp.mfs.iter_mut() {
            let n = mf.params().len();
            mf.set_params(&p[k..k + n]);
            k += n;
        }
    }
}

/// Jang's hybrid learning from `init` on `train`, watching `check`.
pub fn train(
    init: Fis,
    train: &DataSet,
    check: Option<&DataSet>,
    opts: &TrainOptions,
) -> Result<Trained> {
    check_data(&init, train, "training")?;
    if let Some(c) = check {
        check_data(&init, c, "checking")?;
        if c.is_empty() {
            bail!("the checking set is empty");
        }
    }
    let params = init.n_rules() * (init.n_inputs() + 1);
    if train.len() < params {
        bail!(
            "{} training rows but the ANFIS has {params} consequent parameters ({} rules × {}): need at least {params} rows",
            train.len(),
            init.n_rules(),
            init.n_inputs() + 1
        );
    }
    if opts.epochs == 0 {
        bail!("epochs must be at least 1");
    }
    if !(opts.initial_step.is_finite() && opts.initial_step > 0.0) {
        bail!(
            "the initial step size must be positive, got {}",
            opts.initial_step
        );
    }
    let mut fis = init;
    let mut step = opts.initial_step;
    let mut history: Vec<EpochRecord> = Vec::new();
    let mut best: Option<(f64, usize, Fis)> = None;
    let mut schedule = StepSchedule::default();
    let mut errors: Vec<f64> = Vec::new();
    for epoch in 1..=opts.epochs {
        solve_consequents(&mut fis, train)?;
        let tr = fis.rmse(train);
        let ck = check.map(|c| fis.rmse(c));
        history.push(EpochRecord {
            epoch,
            train_rmse: tr,
            check_rmse: ck,
            step_size: step,
        });
        errors.push(tr);
        let score = ck.unwrap_or(tr);
        if !score.is_finite() {
            bail!("training diverged at epoch {epoch} (non-finite error)");
        }
        if best.as_ref().is_none_or(|(b, _, _)| score < *b) {
            best = Some((score, epoch, fis.clone()));
        }
        if tr <= opts.error_goal || epoch == opts.epochs {
            break;
        }
        let g = premise_gradient(&fis, train);
        let norm = g.iter().map(|v| v * v).sum::<f64>().sqrt();
        if norm > 0.0 && norm.is_finite() {
            let mut p = premise_params(&fis);
            for (pi, gi) in p.iter_mut().zip(&g) {
                *pi -= step * gi / norm;
            }
            set_premise_params(&mut fis, &p);
        }
        step = schedule.next(step, &errors, opts);
    }
    let (_, best_epoch, fis) = best.expect("at least one epoch ran");
    Ok(Trained {
        fis,
        best_epoch,
        history,
    })
}

/// MATLAB's step-size rule (Fuzzy Logic Toolbox, `anfis`, "step-size
/// increase/decrease rate"; as its C engine applies it): after the error of
/// epoch c is known,
///
/// - if the last four changes of the training error went up, down, up, down
///   (e[c−3] > e[c−4], e[c−2] < e[c−3], e[c−1] > e[c−2], e[c] < e[c−1]) and
///   no decrease of the step happened in the last four epochs, the step is
///   multiplied by `step_decrease`;
/// - otherwise, if the error fell four times in a row and no increase
///   happened in the last four epochs, it is multiplied by `step_increase`.
///
/// The schedule keeps the epochs of the last decrease and increase (0 at
/// the start, as MATLAB's engine starts them). Source: MathWorks, Fuzzy
/// Logic Toolbox documentation of `anfis` (options `StepSizeDecreaseRate`,
/// `StepSizeIncreaseRate`: "four consecutive reductions", "two consecutive
/// combinations of one increase and one reduction"), and the toolbox's C
/// engine (`anfisCheckIncreaseSs`, `anfisCheckDecreaseSs`,
/// `anfisUpdateStepSize`) for the order of the checks and the four-epoch
/// wait.
#[derive(Debug, Clone, Copy, Default)]
pub struct StepSchedule {
    last_decrease: usize,
    last_increase: usize,
}

impl StepSchedule {
    /// The step for the next epoch, given the training errors so far
    /// (`errors[c]` is epoch c's, counted from 0) and the current step.
    pub fn next(&mut self, step: f64, errors: &[f64], opts: &TrainOptions) -> f64 {
        let Some(c) = errors.len().checked_sub(1) else {
            return step;
        };
        if c < 4 {
            return step;
        }
        if opts.step_rule == StepRule::Legacy {
            return legacy_next_step(step, &errors[c - 4..=c], opts);
        }
        let e = &errors[c - 4..=c];
        let up_down_up_down = e[1] > e[0] && e[2] < e[1] && e[3] > e[2] && e[4] < e[3];
        if c - self.last_decrease >= 4 && up_down_up_down && opts.step_decrease != 1.0 {
            self.last_decrease = c;
            return step * opts.step_decrease;
        }
        let four_down = e[1] < e[0] && e[2] < e[1] && e[3] < e[2] && e[4] < e[3];
        if c - self.last_increase >= 4 && four_down && opts.step_increase != 1.0 {
            self.last_increase = c;
            return step * opts.step_increase;
        }
        step
    }
}

/// [`StepRule::Legacy`] on the last five training errors.
fn legacy_next_step(step: f64, e: &[f64], opts: &TrainOptions) -> f64 {
    let down = |a: usize| e[a + 1] < e[a];
    if (0..4).all(down) {
        step * opts.step_increase
    } else if !down(0) && down(1) && !down(2) && down(3)
        || down(0) && !down(1) && down(2) && !down(3)
    {
        step * opts.step_decrease
    } else {
        step
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The step after each epoch for a constructed training-error history.
    fn steps(rule: StepRule, errors: &[f64]) -> Vec<f64> {
        let opts = TrainOptions {
            step_rule: rule,
            ..Default::default()
        };
        let mut schedule = StepSchedule::default();
        let mut step = 1.0;
        (1..=errors.len())
            .map(|n| {
                step = schedule.next(step, &errors[..n], &opts);
                step
            })
            .collect()
    }

    fn close(a: &[f64], b: &[f64]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12)
    }

    #[test]
    fn matlab_step_rule_grows_after_four_decreases_then_waits_four_epochs() {
        let falling: Vec<f64> = (0..10).map(|i| 10.0 - i as f64).collect();
        let got = steps(StepRule::Matlab, &falling);
        let want = [1.0, 1.0, 1.0, 1.0, 1.1, 1.1, 1.1, 1.1, 1.21, 1.21];
        assert!(close(&got, &want), "{got:?}");
        // quadtune 0.1's rule grew it every epoch from the fifth on.
        let legacy = steps(StepRule::Legacy, &falling);
        assert!((legacy[9] - 1.1f64.powi(6)).abs() < 1e-12, "{legacy:?}");
    }

    #[test]
    fn matlab_step_rule_shrinks_after_up_down_up_down_only_then_waits() {
        // Up, down, up, down ending at epoch 4; then the opposite phase at 5
        // (which MATLAB ignores), the same phase again at 6 (too soon) and 8.
        let zigzag = [5.0, 6.0, 4.0, 5.0, 3.0, 4.0, 2.0, 3.0, 1.0, 2.0, 0.5];
        let got = steps(StepRule::Matlab, &zigzag);
        let want = [1.0, 1.0, 1.0, 1.0, 0.9, 0.9, 0.9, 0.9, 0.81, 0.81, 0.81];
        assert!(close(&got, &want), "{got:?}");
        let legacy = steps(StepRule::Legacy, &zigzag);
        assert!((legacy[10] - 0.9f64.powi(7)).abs() < 1e-12, "{legacy:?}");
    }

    #[test]
    fn a_flat_or_short_history_keeps_the_step() {
        assert!(close(&steps(StepRule::Matlab, &[1.0; 8]), &[1.0; 8]));
        assert!(close(
            &steps(StepRule::Matlab, &[4.0, 3.0, 2.0, 1.0]),
            &[1.0; 4]
        ));
    }

    #[test]
    fn genfis1_gauss_neighbours_cross_at_half() {
        let mut d = DataSet::new(1);
        for i in 0..=10 {
            d.push(&[i as f64], 0.0);
        }
        let fis = genfis1("t", &d, &[3], MfKind::Gauss, &[]).unwrap();
        let m = &fis.inputs[0].mfs;
        assert_eq!(
            m.iter().map(|m| m.centre()).collect::<Vec<_>>(),
            vec![0.0, 5.0, 10.0]
        );
        assert!((m[0].log_mu(2.5).exp() - 0.5).abs() < 1e-12);
        let b = genfis1("t", &d, &[3], MfKind::Bell, &[]).unwrap();
        assert!((b.inputs[0].mfs[1].log_mu(7.5).exp() - 0.5).abs() < 1e-12);
    }

    /// The analytic premise gradient matches central finite differences.
    #[test]
    fn premise_gradient_matches_finite_differences() {
        for kind in [MfKind::Gauss, MfKind::Bell] {
            let mut d = DataSet::new(2);
            for i in 0..40 {
                let (a, b) = ((i as f64 * 0.37).sin() * 2.0, (i as f64 * 0.91).cos());
                d.push(&[a, b], (a * b).sin() + 0.3 * a);
            }
            let mut fis = genfis1("t", &d, &[3, 2], kind, &[]).unwrap();
            solve_consequents(&mut fis, &d).unwrap();
            // Move the premises off the symmetric start.
            let mut p = premise_params(&fis);
            for (k, v) in p.iter_mut().enumerate() {
                *v += 0.05 * ((k as f64) * 1.3).sin();
            }
            set_premise_params(&mut fis, &p);
            let g = premise_gradient(&fis, &d);
            let sse = |f: &Fis| d.rows().map(|(x, y)| (f.eval(x) - y).powi(2)).sum::<f64>();
            for k in 0..p.len() {
                let h = 1e-6;
                let mut a = fis.clone();
                let mut pa = p.clone();
                pa[k] += h;
                set_premise_params(&mut a, &pa);
                let mut b = fis.clone();
                let mut pb = p.clone();
                pb[k] -= h;
                set_premise_params(&mut b, &pb);
                let fd = (sse(&a) - sse(&b)) / (2.0 * h);
                assert!(
                    (fd - g[k]).abs() < 1e-5 * (1.0 + fd.abs()),
                    "{kind:?} param {k}: {fd} vs {}",
                    g[k]
                );
            }
        }
    }

    #[test]
    fn too_few_rows_is_an_error() {
        let mut d = DataSet::new(2);
        for i in 0..10 {
            d.push(&[i as f64, (i * i) as f64], 1.0);
        }
        let fis = genfis1("t", &d, &[3, 3], MfKind::Gauss, &[]).unwrap();
        let e = train(fis, &d, None, &TrainOptions::default())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("10 training rows but the ANFIS has 27 consequent parameters"),
            "{e}"
        );
    }
}

#[cfg(test)]
mod ill_conditioned {
    use super::*;

    /// Two identical inputs make the least-squares matrix rank-deficient; the
    /// SVD cut-off returns the minimum-norm solution instead of noise.
    #[test]
    fn rank_deficient_least_squares_stays_finite_and_accurate() {
        let mut d = DataSet::new(2);
        for i in 0..200 {
            let x = (i as f64 * 0.05).sin();
            d.push(&[x, x], 2.0 * x + 0.5);
        }
        let init = genfis1("dup", &d, &[3, 3], MfKind::Gauss, &[]).unwrap();
        let t = train(
            init,
            &d,
            None,
            &TrainOptions {
                epochs: 3,
                ..Default::default()
            },
        )
        .unwrap();
        let rmse = t.fis.rmse(&d);
        assert!(rmse < 1e-9, "rank-deficient fit RMSE {rmse}");
        let largest = t
            .fis
            .consequents
            .iter()
            .flatten()
            .fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(
            largest.is_finite() && largest < 100.0,
            "coefficients blew up: {largest}"
        );
    }
}
