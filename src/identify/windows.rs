//! The prepared log cut into windows (multiple shooting, docs/identify.md):
//! each airborne segment tiled with attitude windows and, independently,
//! with vertical windows, back to back, each starting the warm-up and the
//! largest delay into its segment (its commands must exist). Each kind's windows
//! are numbered in time order and fold k holds those whose number is k
//! modulo `folds`: one fold is held out, the others fit.

use super::track::Track;
use crate::config::identify::IdentifyConfig;
use crate::kernel::replay::{ReplayWindow, ATTITUDE_WINDOW, VERTICAL_WINDOW};
use anyhow::{bail, Result};

/// A window holds at most this many samples: llvmpipe stops an invocation
/// after about 65,535 loop iterations (docs/design.md §7).
pub const MAX_WINDOW_SAMPLES: usize = 2000;

#[derive(Debug, Clone)]
pub struct Windows {
    pub list: Vec<ReplayWindow>,
    pub fold: Vec<usize>,
    /// Window i is held out.
    pub held_out: Vec<bool>,
}

impl Windows {
    /// The windows that fit (or are held out), as indices.
    pub fn indices(&self, held_out: bool) -> Vec<usize> {
        (0..self.list.len())
            .filter(|i| self.held_out[*i] == held_out)
            .collect()
    }

    pub fn kind_name(kind: u32) -> &'static str {
        if kind == VERTICAL_WINDOW {
            "vertical"
        } else {
            "attitude"
        }
    }
}

/// Samples a window of `seconds` spans on a grid of `dt` (both ends).
fn samples_of(seconds: f64, dt: f64, what: &str) -> Result<usize> {
    let n = (seconds / dt).round() as usize + 1;
    if n < 3 {
        bail!(
            "identify.{what} ({seconds} s) holds fewer than 3 samples at this log's {:.0} Hz",
            1.0 / dt
        );
    }
    if n > MAX_WINDOW_SAMPLES {
        bail!(
            "identify.{what} ({seconds} s) holds {n} samples at this log's {:.0} Hz; a window holds at most {MAX_WINDOW_SAMPLES}",
            1.0 / dt
        );
    }
    Ok(n)
}

pub fn cut(track: &Track, cfg: &IdentifyConfig, max_delay: usize) -> Result<Windows> {
    let mut list = Vec::new();
    let mut fold = Vec::new();
    let warm = (cfg.warmup / track.dt).round() as usize;
    for (kind, seconds, what) in [
        (ATTITUDE_WINDOW, cfg.attitude_window, "attitude_window"),
        (VERTICAL_WINDOW, cfg.vertical_window, "vertical_window"),
    ] {
        let n = samples_of(seconds, track.dt, what)?;
        let mut count = 0usize;
        for &(a, b) in &track.segments {
            let mut first = a + max_delay + warm;
            while first + n <= b {
                list.push(ReplayWindow {
                    first: first as u32,
                    len: n as u32,
                    kind,
                    warm: warm as u32,
                });
                fold.push(count % cfg.folds);
                count += 1;
                first += n - 1;
            }
        }
        if count < cfg.folds {
            bail!(
                "the log's airborne segments hold {count} {} windows of {seconds} s; identification needs at least {} (one per fold: fly longer, or shorten identify.{what})",
                Windows::kind_name(kind),
                cfg.folds
            );
        }
    }
    let held_out = fold.iter().map(|f| *f == cfg.holdout_fold).collect();
    Ok(Windows {
        list,
        fold,
        held_out,
    })
}
