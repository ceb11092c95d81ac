//! A caller's points checked against a space before anything flies: the
//! shape, every coordinate finite, every coordinate inside the box (or
//! clamped onto it when asked). Messages name the row and the coordinate.

use crate::error::bad;
use anyhow::Result;

/// The rows of a row-major `n × dim` block, checked. `clip` clamps a
/// coordinate outside `[lower, upper]` onto the box instead of refusing it;
/// a non-finite one is refused either way.
pub fn check(
    data: &[f64],
    dim: usize,
    lower: &[f64],
    upper: &[f64],
    names: &[String],
    clip: bool,
) -> Result<Vec<Vec<f64>>> {
    if dim == 0 || data.len() % dim != 0 {
        return Err(bad(format!(
            "X has {} numbers, not a whole number of points of dimension {dim}",
            data.len()
        )));
    }
    let mut rows = Vec::with_capacity(data.len() / dim);
    for (r, row) in data.chunks(dim).enumerate() {
        let mut out = row.to_vec();
        for (d, v) in out.iter_mut().enumerate() {
            if !v.is_finite() {
                return Err(bad(format!(
                    "X row {r}, dimension {d} ({}): {v} is not a finite number",
                    names[d]
                )));
            }
            if *v < lower[d] || *v > upper[d] {
                if !clip {
                    return Err(bad(format!(
                        "X row {r}, dimension {d} ({}): {v} is outside [{}, {}] (clip=True clamps onto the box)",
                        names[d], lower[d], upper[d]
                    )));
                }
                *v = v.clamp(lower[d], upper[d]);
            }
        }
        rows.push(out);
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names() -> Vec<String> {
        vec!["a.x".into(), "a.y".into()]
    }

    #[test]
    fn names_the_row_and_the_coordinate() {
        let (lo, hi) = ([0.0, 0.0], [1.0, 1.0]);
        let e = check(&[0.5, 0.5, 0.5, 2.0], 2, &lo, &hi, &names(), false).unwrap_err();
        assert_eq!(
            e.to_string(),
            "X row 1, dimension 1 (a.y): 2 is outside [0, 1] (clip=True clamps onto the box)"
        );
        let e = check(&[f64::NAN, 0.5], 2, &lo, &hi, &names(), true).unwrap_err();
        assert!(
            e.to_string().contains("row 0, dimension 0 (a.x): NaN"),
            "{e}"
        );
        let e = check(&[0.5, 0.5, 0.5], 2, &lo, &hi, &names(), false).unwrap_err();
        assert!(e.to_string().contains("3 numbers"), "{e}");
    }

    #[test]
    fn clip_clamps_onto_the_box() {
        let rows = check(&[-1.0, 3.0], 2, &[0.0, 0.0], &[1.0, 1.0], &names(), true).unwrap();
        assert_eq!(rows, vec![vec![0.0, 1.0]]);
    }
}
