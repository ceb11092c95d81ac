//! Standard test functions for checking an optimiser before trusting it with
//! a controller (`quadtune optimize`): each has its minimum 0.

/// A test function, with its usual search box.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum TestFunction {
    /// Σ xᵢ²; minimum at 0.
    Sphere,
    /// Σ 10^(6(i−1)/(n−1)) xᵢ² (condition 10⁶); minimum at 0.
    Ellipsoid,
    /// Σ 100(xᵢ₊₁ − xᵢ²)² + (1 − xᵢ)²; minimum at 1.
    Rosenbrock,
    /// 10n + Σ (xᵢ² − 10 cos 2πxᵢ); minimum at 0, ~10ⁿ local minima.
    Rastrigin,
}

impl TestFunction {
    pub fn eval(self, x: &[f64]) -> f64 {
        let n = x.len();
        match self {
            TestFunction::Sphere => x.iter().map(|v| v * v).sum(),
            TestFunction::Ellipsoid => x
                .iter()
                .enumerate()
                .map(|(i, v)| {
                    let e = if n > 1 {
                        6.0 * i as f64 / (n - 1) as f64
                    } else {
                        0.0
                    };
                    10f64.powf(e) * v * v
                })
                .sum(),
            TestFunction::Rosenbrock => x
                .windows(2)
                .map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2))
                .sum(),
            TestFunction::Rastrigin => {
                10.0 * n as f64
                    + x.iter()
                        .map(|v| v * v - 10.0 * (std::f64::consts::TAU * v).cos())
                        .sum::<f64>()
            }
        }
    }

    /// The usual box: [−5.12, 5.12] for Rastrigin, [−5, 5] otherwise.
    pub fn default_bounds(self) -> (f64, f64) {
        match self {
            TestFunction::Rastrigin => (-5.12, 5.12),
            _ => (-5.0, 5.0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::TestFunction::*;

    #[test]
    fn minima_are_zero_where_they_should_be() {
        assert_eq!(Sphere.eval(&[0.0; 5]), 0.0);
        assert_eq!(Ellipsoid.eval(&[0.0; 5]), 0.0);
        assert_eq!(Rosenbrock.eval(&[1.0; 5]), 0.0);
        assert_eq!(Rastrigin.eval(&[0.0; 5]), 0.0);
        assert_eq!(Ellipsoid.eval(&[0.0, 0.0, 1.0]), 1e6);
        assert_eq!(Rosenbrock.eval(&[0.0, 0.0]), 1.0);
    }
}
