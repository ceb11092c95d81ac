//! PNG figures (plotters, bitmap backend). The font is DejaVu Sans, embedded
//! (assets/, Bitstream Vera licence) so figures render on machines with no fonts.

use anyhow::{anyhow, Result};
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

static FONT: Once = Once::new();

fn register_font() {
    FONT.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../../assets/DejaVuSans.ttf");
        // The font is embedded and known to parse; a failure would only lose the labels.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, bytes);
    });
}

/// One line of a figure.
pub struct Series<'a> {
    pub name: &'a str,
    pub points: Vec<(f64, f64)>,
    /// Dashed-looking thin line for references.
    pub thin: bool,
}

const PALETTE: [RGBColor; 6] = [
    RGBColor(0, 0, 0),
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
];

/// Decimates a series to at most `max` points, keeping the first and last.
pub fn decimate(points: Vec<(f64, f64)>, max: usize) -> Vec<(f64, f64)> {
    if points.len() <= max || max < 2 {
        return points;
    }
    let every = points.len().div_ceil(max - 1);
    let last = *points.last().unwrap();
    let mut out: Vec<_> = points.into_iter().step_by(every).collect();
    out.push(last);
    out
}

/// The axes' ranges from the data's: an empty or single-valued x range
/// becomes [0, 1], a y range the value ± `half`; y is padded by 6 %.
fn drawable(x: (f64, f64), y: (f64, f64), half: f64) -> ((f64, f64), (f64, f64)) {
    let x = if x.0 < x.1 { x } else { (0.0, 1.0) };
    let (y0, y1) = if y.0 < y.1 {
        y
    } else {
        let c = if y.0.is_finite() { y.0 } else { 0.0 };
        (c - half, c + half)
    };
    let pad = 0.06 * (y1 - y0);
    (x, (y0 - pad, y1 + pad))
}

/// Draws `series` against a shared x axis into a PNG at `path` (atomically).
pub fn line_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<()> {
    register_font();
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for s in series {
        for &(x, y) in &s.points {
            if x.is_finite() && y.is_finite() {
                x0 = x0.min(x);
                x1 = x1.max(x);
                y0 = y0.min(y);
                y1 = y1.max(y);
            }
        }
    }
    let ((x0, x1), (y0, y1)) = drawable((x0, x1), (y0, y1), 1e-3);
    crate::fsutil::write_atomic_with(path, |tmp| {
        let root = BitMapBackend::new(tmp, (900, 520)).into_drawing_area();
        let err = |e: &dyn std::fmt::Display| anyhow!("drawing {}: {e}", path.display());
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(42)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(|e| err(&e))?;
        for (i, s) in series.iter().enumerate() {
            let color = PALETTE[i % PALETTE.len()];
            let style = if s.thin {
                color.stroke_width(1)
            } else {
                color.stroke_width(2)
            };
            chart
                .draw_series(LineSeries::new(s.points.iter().cloned(), style))
                .map_err(|e| err(&e))?
                .label(s.name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 22, y)], color.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .border_style(BLACK)
            .background_style(WHITE.mix(0.85))
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(|e| err(&e))?;
        root.present().map_err(|e| err(&e))?;
        Ok(())
    })
}

/// One box of a box plot: a name and its values (non-finite ones are left out).
pub struct BoxGroup<'a> {
    pub name: String,
    pub values: &'a [f64],
}

/// q-quantile by nearest rank (the ⌈q·n⌉-th smallest) of sorted values.
pub fn nearest_rank(sorted: &[f64], q: f64) -> f64 {
    let n = sorted.len();
    sorted[((q * n as f64).ceil() as usize).clamp(1, n) - 1]
}

/// A box plot on a log₁₀ axis: boxes from the 25th to the 75th percentile,
/// the median, whiskers to the 10th and 90th, dots for the min and max.
/// Values must be positive to appear (costs are).
pub fn box_plot(path: &Path, title: &str, y_label: &str, groups: &[BoxGroup]) -> Result<()> {
    register_font();
    let logs: Vec<Vec<f64>> = groups
        .iter()
        .map(|g| {
            let mut v: Vec<f64> = g
                .values
                .iter()
                .filter(|v| v.is_finite() && **v > 0.0)
                .map(|v| v.log10())
                .collect();
            v.sort_by(f64::total_cmp);
            v
        })
        .collect();
    let all = logs.iter().flatten();
    let (mut y0, mut y1) = all.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
        (a.min(v), b.max(v))
    });
    if !(y0 < y1) {
        let c = if y0.is_finite() { y0 } else { 0.0 };
        (y0, y1) = (c - 0.5, c + 0.5);
    }
    let pad = 0.08 * (y1 - y0);
    let (y0, y1) = (y0 - pad, y1 + pad);
    let n = groups.len().max(1) as f64;
    crate::fsutil::write_atomic_with(path, |tmp| {
        let root = BitMapBackend::new(tmp, (1000, 560)).into_drawing_area();
        let err = |e: &dyn std::fmt::Display| anyhow!("drawing {}: {e}", path.display());
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(46)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..n, y0..y1)
            .map_err(|e| err(&e))?;
        let names: Vec<String> = groups.iter().map(|g| g.name.clone()).collect();
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(groups.len() * 2 + 1)
            .x_label_formatter(&|x| {
                let k = x.floor() as usize;
                if (x - k as f64 - 0.5).abs() < 0.26 && k < names.len() {
                    names[k].clone()
                } else {
                    String::new()
                }
            })
            .y_desc(y_label)
            .y_label_formatter(&|v| format!("1e{v:.1}"))
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(|e| err(&e))?;
        for (k, v) in logs.iter().enumerate() {
            if v.is_empty() {
                continue;
            }
            let color = PALETTE[(k + 1) % PALETTE.len()];
            let x = k as f64 + 0.5;
            let q = |p| nearest_rank(v, p);
            let (lo, q1, med, q3, hi) = (q(0.1), q(0.25), q(0.5), q(0.75), q(0.9));
            let elems: Vec<PathElement<(f64, f64)>> = vec![
                PathElement::new(vec![(x, lo), (x, q1)], color.stroke_width(2)),
                PathElement::new(vec![(x, q3), (x, hi)], color.stroke_width(2)),
                PathElement::new(vec![(x - 0.1, lo), (x + 0.1, lo)], color.stroke_width(2)),
                PathElement::new(vec![(x - 0.1, hi), (x + 0.1, hi)], color.stroke_width(2)),
                PathElement::new(vec![(x - 0.3, med), (x + 0.3, med)], BLACK.stroke_width(3)),
            ];
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(x - 0.3, q1), (x + 0.3, q3)],
                    color.mix(0.35).filled(),
                )))
                .map_err(|e| err(&e))?;
            chart.draw_series(elems).map_err(|e| err(&e))?;
            chart
                .draw_series(
                    [v[0], v[v.len() - 1]]
                        .into_iter()
                        .map(|y| Circle::new((x, y), 3, color.filled())),
                )
                .map_err(|e| err(&e))?;
        }
        root.present().map_err(|e| err(&e))?;
        Ok(())
    })
}

/// One band of a band chart: a median line and an inter-quartile band over x.
pub struct Band<'a> {
    pub name: &'a str,
    /// (x, q1, median, q3); the y values must be positive to appear.
    pub points: Vec<(f64, f64, f64, f64)>,
}

/// Median lines with their inter-quartile bands on a log₁₀ y axis (the
/// study's convergence figure: best cost over seeds against flights).
pub fn band_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    bands: &[Band],
) -> Result<()> {
    register_font();
    let ok = |v: f64| v.is_finite() && v > 0.0;
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for b in bands {
        for &(x, q1, _, q3) in b.points.iter().filter(|p| ok(p.1) && ok(p.3)) {
            (x0, x1) = (x0.min(x), x1.max(x));
            (y0, y1) = (y0.min(q1.log10()), y1.max(q3.log10()));
        }
    }
    let ((x0, x1), (y0, y1)) = drawable((x0, x1), (y0, y1), 0.5);
    crate::fsutil::write_atomic_with(path, |tmp| {
        let root = BitMapBackend::new(tmp, (960, 560)).into_drawing_area();
        let err = |e: &dyn std::fmt::Display| anyhow!("drawing {}: {e}", path.display());
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(42)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .y_label_formatter(&|v| format!("{:.3}", 10f64.powf(*v)))
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(|e| err(&e))?;
        for (i, b) in bands.iter().enumerate() {
            let color = PALETTE[(i + 1) % PALETTE.len()];
            let pts: Vec<_> = b
                .points
                .iter()
                .filter(|p| ok(p.1) && ok(p.2) && ok(p.3))
                .collect();
            let mut outline: Vec<(f64, f64)> = pts.iter().map(|p| (p.0, p.1.log10())).collect();
            outline.extend(pts.iter().rev().map(|p| (p.0, p.3.log10())));
            chart
                .draw_series(std::iter::once(Polygon::new(
                    outline,
                    color.mix(0.18).filled(),
                )))
                .map_err(|e| err(&e))?;
            chart
                .draw_series(LineSeries::new(
                    pts.iter().map(|p| (p.0, p.2.log10())),
                    color.stroke_width(2),
                ))
                .map_err(|e| err(&e))?
                .label(b.name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 22, y)], color.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .border_style(BLACK)
            .background_style(WHITE.mix(0.85))
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(|e| err(&e))?;
        root.present().map_err(|e| err(&e))?;
        Ok(())
    })
}

/// A swarm's convergence: cost against iteration on a log₁₀ axis (the best
/// cost falls by orders of magnitude, which a linear axis flattens against
/// zero), integer iterations 1…n, the legend in its own strip under the plot
/// so it never covers a curve. Points that are not positive are left out.
pub fn convergence_chart(path: &Path, title: &str, y_label: &str, series: &[Series]) -> Result<()> {
    register_font();
    let ok = |y: f64| y.is_finite() && y > 0.0;
    let mut n = 1.0f64;
    let (mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY);
    for s in series {
        for &(x, y) in s.points.iter().filter(|p| ok(p.1)) {
            n = n.max(x);
            (y0, y1) = (y0.min(y), y1.max(y));
        }
    }
    if !(y0 <= y1) {
        (y0, y1) = (1.0, 10.0);
    }
    // Drawn in log₁₀ units, labelled with the costs themselves: plotters'
    // own log axis draws no label inside a single decade, which a converged
    // swarm usually spans.
    let (y0, y1) = ((y0 / 1.25).log10(), (y1 * 1.25).log10());
    let last = (n as i64).max(2);
    crate::fsutil::write_atomic_with(path, |tmp| {
        let root = BitMapBackend::new(tmp, (900, 560)).into_drawing_area();
        let err = |e: &dyn std::fmt::Display| anyhow!("drawing {}: {e}", path.display());
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let (plot, legend) = root.split_vertically(500);
        let mut chart = ChartBuilder::on(&plot)
            .caption(title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(42)
            .y_label_area_size(80)
            .build_cartesian_2d(1i64..last, y0..y1)
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc("iteration")
            .y_desc(y_label)
            .x_labels((last as usize).min(12))
            .x_label_formatter(&|x| format!("{x}"))
            .y_label_formatter(&|v| significant(10f64.powf(*v)))
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(|e| err(&e))?;
        let mut x = 90;
        for (i, s) in series.iter().enumerate() {
            let color = PALETTE[i % PALETTE.len()];
            let style = color.stroke_width(if s.thin { 1 } else { 2 });
            chart
                .draw_series(LineSeries::new(
                    s.points
                        .iter()
                        .filter(|p| ok(p.1))
                        .map(|&(x, y)| (x.round() as i64, y.log10())),
                    style,
                ))
                .map_err(|e| err(&e))?;
            legend
                .draw(&PathElement::new(vec![(x, 30), (x + 26, 30)], style))
                .map_err(|e| err(&e))?;
            legend
                .draw(&Text::new(
                    s.name.to_string(),
                    (x + 34, 22),
                    ("sans-serif", 15),
                ))
                .map_err(|e| err(&e))?;
            x += 60 + 8 * s.name.chars().count() as i32;
        }
        root.present().map_err(|e| err(&e))?;
        Ok(())
    })
}

/// A cost as a tick label: three significant digits, in scientific notation
/// outside [0.01, 10⁵).
fn significant(v: f64) -> String {
    if (0.01..1e5).contains(&v.abs()) {
        let decimals = (2 - v.abs().log10().floor() as i32).max(0) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.2e}")
    }
}
