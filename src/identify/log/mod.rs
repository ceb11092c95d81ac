//! Flight logs in, as streams in quadtune's frame (body FLU, earth z up,
//! SI; docs/identify.md): the motor commands in the airframe's command
//! units, the gyro, the attitude quaternion, the position and velocity,
//! each with its own timestamps. [`read`] takes a ULog ([`px4`], through
//! [`ulog`]) or quadtune's CSV schema ([`csv`]).

pub mod csv;
pub mod px4;
pub mod ulog;

use crate::config::AirframeConfig;
use anyhow::{bail, Result};
use std::path::Path;

/// One measured quantity over time: its source's name (for messages),
/// timestamps (s) and values.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Stream<const N: usize> {
    pub source: String,
    pub t: Vec<f64>,
    pub v: Vec<[f64; N]>,
}

impl<const N: usize> Stream<N> {
    pub fn named(source: &str) -> Stream<N> {
        Stream {
            source: source.to_string(),
            t: Vec::new(),
            v: Vec::new(),
        }
    }

    /// The median interval between samples, s (∞ with fewer than two).
    pub fn median_interval(&self) -> f64 {
        let mut d: Vec<f64> = self
            .t
            .windows(2)
            .map(|w| w[1] - w[0])
            .filter(|d| *d > 0.0)
            .collect();
        if d.is_empty() {
            return f64::INFINITY;
        }
        d.sort_by(f64::total_cmp);
        d[d.len() / 2]
    }
}

/// A flight log in quadtune's frame.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FlightLog {
    /// What it was read from, for messages and reports.
    pub origin: String,
    /// Motor commands in the airframe's command units, in its motor order.
    pub motors: Stream<4>,
    /// Body rates p, q, r, rad/s (bias included).
    pub gyro: Stream<3>,
    /// Attitude quaternion w, x, y, z (body FLU to earth z-up).
    pub attitude: Stream<4>,
    pub position: Stream<3>,
    pub velocity: Stream<3>,
    /// What preparation should know (e.g. which topic gave the motors).
    pub notes: Vec<String>,
}

/// Reads `path` by its extension: `.ulg` (PX4's ULog) or `.csv`
/// (quadtune's schema), for the airframe whose commands it holds.
pub fn read(path: &Path, airframe: &AirframeConfig) -> Result<FlightLog> {
    match path.extension().and_then(|e| e.to_str()) {
        Some("ulg") => px4::read(path, airframe),
        Some("csv") => csv::read(path),
        _ => bail!(
            "{}: a flight log must be a PX4 ULog (.ulg) or a CSV in quadtune's schema (.csv)",
            path.display()
        ),
    }
}
