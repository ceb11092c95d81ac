//! Numeric data sets for ANFIS training: any CSV whose last column is the
//! output. A first row that is not all numbers is taken as a header. Errors
//! name the line (and column).

use anyhow::{bail, Context, Result};
use std::path::Path;

/// Rows of inputs with one output each.
#[derive(Debug, Clone, PartialEq)]
pub struct DataSet {
    pub n_inputs: usize,
    /// Row-major inputs, `len() × n_inputs`.
    pub x: Vec<f64>,
    pub y: Vec<f64>,
}

/// The first row's column count, within `limits::MAX_INPUTS` inputs + 1 output.
fn check_width(width: usize, line_no: usize) -> Result<usize> {
    if width > crate::limits::MAX_INPUTS + 1 {
        bail!(
            "line {line_no}: {width} columns; at most {} inputs and one output are allowed",
            crate::limits::MAX_INPUTS
        );
    }
    Ok(width)
}

impl DataSet {
    pub fn new(n_inputs: usize) -> DataSet {
        DataSet {
            n_inputs,
            x: Vec::new(),
            y: Vec::new(),
        }
    }

    pub fn push(&mut self, x: &[f64], y: f64) {
        debug_assert_eq!(x.len(), self.n_inputs);
        self.x.extend_from_slice(x);
        self.y.push(y);
    }

    pub fn len(&self) -> usize {
        self.y.len()
    }

    pub fn is_empty(&self) -> bool {
        self.y.is_empty()
    }

    pub fn row(&self, i: usize) -> &[f64] {
        &self.x[i * self.n_inputs..(i + 1) * self.n_inputs]
    }

    pub fn rows(&self) -> impl Iterator<Item = (&[f64], f64)> + '_ {
        self.x
            .chunks(self.n_inputs.max(1))
            .zip(self.y.iter().cloned())
    }

    /// Range [min, max] of input i.
    pub fn input_range(&self, i: usize) -> [f64; 2] {
        let mut r = [f64::INFINITY, f64::NEG_INFINITY];
        for k in 0..self.len() {
            let v = self.row(k)[i];
            r[0] = r[0].min(v);
            r[1] = r[1].max(v);
        }
        r
    }

    pub fn output_range(&self) -> [f64; 2] {
        let lo = self.y.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = self.y.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        [lo, hi]
    }

    /// Splits into (training, checking) with a seeded shuffle; `fraction` of the rows train.
    pub fn split(&self, fraction: f64, seed: u64) -> (DataSet, DataSet) {
        let perm = crate::rng::permutation(seed, 0x5917, self.len());
        let n_train = ((self.len() as f64) * fraction).round() as usize;
        let mut a = DataSet::new(self.n_inputs);
        let mut b = DataSet::new(self.n_inputs);
        for (k, &i) in perm.iter().enumerate() {
            let t = if k < n_train { &mut a } else { &mut b };
            t.push(self.row(i), self.y[i]);
        }
        (a, b)
    }

    pub fn load_csv(path: &Path) -> Result<DataSet> {
        let text = crate::fsutil::read_text(path, crate::limits::MAX_CSV_BYTES, "data file")?;
        DataSet::parse_csv(&text).with_context(|| format!("data file {}", path.display()))
    }

    /// Parses comma-separated numbers (blank lines and `#` comments skipped).
    pub fn parse_csv(text: &str) -> Result<DataSet> {
        let mut set: Option<DataSet> = None;
        let mut width = 0;
        for (ln, line) in text.lines().enumerate() {
            let line_no = ln + 1;
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let cells: Vec<&str> = line.split(',').map(|c| c.trim()).collect();
            let parsed: Vec<Option<f64>> = cells.iter().map(|c| c.parse::<f64>().ok()).collect();
            if set.is_none() {
                if parsed.iter().any(|p| p.is_none()) && parsed.iter().all(|p| p.is_none()) {
                    // A header row: names only.
                    width = check_width(cells.len(), line_no)?;
                    set = Some(DataSet::new(width.saturating_sub(1)));
                    continue;
                }
                width = check_width(cells.len(), line_no)?;
                set = Some(DataSet::new(width.saturating_sub(1)));
            }
            if cells.len() != width {
                bail!(
                    "line {line_no}: expected {width} columns, found {}",
                    cells.len()
                );
            }
            let mut row = Vec::with_capacity(width);
            for (col, (cell, p)) in cells.iter().zip(&parsed).enumerate() {
                match p {
                    Some(v) if v.is_finite() => row.push(*v),
                    Some(_) => bail!(
                        "line {line_no}, column {}: {cell} is not a finite number",
                        col + 1
                    ),
                    None => bail!(
                        "line {line_no}, column {}: {cell:?} is not a number",
                        col + 1
                    ),
                }
            }
            let s = set.as_mut().unwrap();
            s.push(&row[..width - 1], row[width - 1]);
        }
        let set = match set {
            Some(s) if !s.is_empty() => s,
            _ => bail!("no data rows"),
        };
        if width < 2 {
            bail!("need at least one input column and one output column, found {width} column");
        }
        Ok(set)
    }

    /// Writes the set as CSV with a header.
    pub fn to_csv(&self, names: &[&str]) -> String {
        let mut out = names.join(",") + "\n";
        for (x, y) in self.rows() {
            for v in x {
                out += &format!("{v},");
            }
            out += &format!("{y}\n");
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_with_header_and_rejects_bad_rows() {
        let d = DataSet::parse_csv("e,de,u\n1,2,3\n4,5,6\n").unwrap();
        assert_eq!(
            (d.n_inputs, d.len(), d.row(1), d.y[1]),
            (2, 2, &[4.0, 5.0][..], 6.0)
        );
        let err = |t: &str| format!("{:#}", DataSet::parse_csv(t).unwrap_err());
        assert_eq!(err("1,2,3\n4,5\n"), "line 2: expected 3 columns, found 2");
        assert_eq!(
            err("1,2,3\n4,abc,6\n"),
            "line 2, column 2: \"abc\" is not a number"
        );
        assert_eq!(
            err("1,2,3\nNaN,5,6\n"),
            "line 2, column 1: NaN is not a finite number"
        );
        assert_eq!(
            err("1,2,3\n4,inf,6\n"),
            "line 2, column 2: inf is not a finite number"
        );
        assert_eq!(err("a,b\n"), "no data rows");
        assert_eq!(
            err("1\n2\n"),
            "need at least one input column and one output column, found 1 column"
        );
    }

    #[test]
    fn split_is_seeded_and_complete() {
        let mut d = DataSet::new(1);
        for i in 0..100 {
            d.push(&[i as f64], i as f64);
        }
        let (a, b) = d.split(0.7, 5);
        assert_eq!((a.len(), b.len()), (70, 30));
        assert_eq!(d.split(0.7, 5), (a.clone(), b));
        assert_ne!(d.split(0.7, 6).0, a);
        let mut all: Vec<f64> = a.y.iter().chain(&d.split(0.7, 5).1.y).cloned().collect();
        all.sort_by(f64::total_cmp);
        assert_eq!(all, d.y);
    }
}
