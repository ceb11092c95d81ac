//! The paper's figures: responses against references (Figs 6–11).

use super::plots;
use crate::channels::CHANNELS;
use crate::sim::record::Recorded;
use anyhow::Result;
use std::path::Path;

/// Figures like the paper's Figs 6–11: one PNG per channel, each flight's
/// response against the (raw) reference of the first flight.
pub fn response_figures(dir: &Path, flights: &[(&str, &Recorded)]) -> Result<()> {
    // Axis label of each channel, in `CHANNELS` order.
    let units = ["x (m)", "y (m)", "z (m)", "φ (rad)", "θ (rad)", "ψ (rad)"];
    for (c, (ch, unit)) in CHANNELS.iter().zip(units).enumerate() {
        let mut series = Vec::new();
        let (_, first) = flights[0];
        let reference: Vec<(f64, f64)> = first
            .samples
            .iter()
            .map(|s| {
                let r = match c {
                    0..=2 => s.raw[c],
                    3 => s.phi_d,
                    4 => s.theta_d,
                    _ => s.raw[3],
                };
                (s.t as f64, r as f64)
            })
            .collect();
        let ref_name = if c == 3 || c == 4 {
            "command"
        } else {
            "reference"
        };
        series.push(plots::Series {
            name: ref_name,
            points: plots::decimate(reference, 3000),
            thin: true,
        });
        for (name, f) in flights {
            let pts: Vec<(f64, f64)> = f
                .samples
                .iter()
                .map(|s| (s.t as f64, s.state[c] as f64))
                .collect();
            series.push(plots::Series {
                name,
                points: plots::decimate(pts, 3000),
                thin: false,
            });
        }
        plots::line_chart(
            &dir.join(format!("response_{ch}.png")),
            &format!("{ch}-state tracking"),
            "t (s)",
            unit,
            &series,
        )?;
    }
    Ok(())
}

/// The plant's inputs of one flight (docs/design.md §10): the four rotor speeds
/// (`rotors.png`) and the three wind components (`wind.png`).
pub fn realism_figures(dir: &Path, flight: &Recorded) -> Result<()> {
    let series = |names: &[&'static str],
                  get: &dyn Fn(&crate::kernel::flight::Sample, usize) -> f32| {
        names
            .iter()
            .enumerate()
            .map(|(i, name)| plots::Series {
                name,
                points: plots::decimate(
                    flight
                        .samples
                        .iter()
                        .map(|s| (s.t as f64, get(s, i) as f64))
                        .collect(),
                    3000,
                ),
                thin: false,
            })
            .collect::<Vec<_>>()
    };
    plots::line_chart(
        &dir.join("rotors.png"),
        "rotor speeds",
        "t (s)",
        "ω (rad/s)",
        &series(&["ω1", "ω2", "ω3", "ω4"], &|s, i| s.rotor[i]),
    )?;
    plots::line_chart(
        &dir.join("wind.png"),
        "wind (earth frame)",
        "t (s)",
        "w (m/s)",
        &series(&["x", "y", "z"], &|s, i| s.wind[i]),
    )
}
