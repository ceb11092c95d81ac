//! Where an exported controller comes from: a `tune` output directory
//! (its config.toml, the four trained ANFIS, results.json's tuned scaling
//! gains, beyond.json's tuned PID and full ANFIS), or a config and a
//! directory of trained ANFIS for the paper's untuned controllers.
//! Before anything is written, the controller is flown in the kernel and
//! its ITAE compared with what the directory's results say it flew, so a
//! directory that does not hold what it claims is refused.

use super::onboard::Params;
use crate::anfis::Fis;
use crate::channels::{CHANNELS, FAMILIES};
use crate::config::Config;
use crate::controllers::{config_gains, flight_params, Controller, Families, Source};
use crate::error::bad;
use crate::kernel::flight::{advance, init_state};
use crate::kernel::params::{FlightParams, Gains, UNIT_GAINS};
use crate::tune::space::Space;
use anyhow::{Context, Result};
use serde_json::Value;
use std::path::Path;

/// A controller ready to export, with the kernel flight it came from.
pub struct Selected {
    pub which: Controller,
    pub cfg: Config,
    pub fp: FlightParams,
    pub gains: Gains,
    pub params: Params,
    /// The four ANFIS flown, before scaling (none for the PID ones).
    pub fis: Option<Vec<Fis>>,
    /// Where it came from and what it is, one line each (the files' comments).
    pub about: Vec<String>,
}

/// 64-bit FNV-1a of a file's bytes.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

fn read_json(dir: &Path, name: &str) -> Result<Value> {
    let path = dir.join(name);
    let text = std::fs::read_to_string(&path).map_err(|e| {
        bad(format!(
            "{}: not a quadtune tune output ({name}: {e})",
            dir.display()
        ))
    })?;
    serde_json::from_str(&text).map_err(|e| {
        bad(format!(
            "{}: {name} is not quadtune's ({e})",
            path.display()
        ))
    })
}

fn number(v: &Value, path: &[&str], file: &str) -> Result<f64> {
    path.iter()
        .try_fold(v, |v, k| v.get(k))
        .and_then(Value::as_f64)
        .ok_or_else(|| bad(format!("{file} has no number at {}", path.join("."))))
}

fn select(
    cfg: Config,
    which: Controller,
    fp: FlightParams,
    gains: Gains,
    fis: Option<Vec<Fis>>,
    about: Vec<String>,
) -> Selected {
    let tau = cfg.reference.prefilter_tau as f32;
    Selected {
        which,
        params: Params::from_flight(&fp, &gains, tau),
        cfg,
        fp,
        gains,
        fis,
        about,
    }
}

/// The selected controller's four ANFIS with its scaling folded in
/// (Gu·A(Ge·e, Gd·ė)), as MATLAB can load them.
pub fn scaled_fis(sel: &Selected) -> Result<Vec<Fis>> {
    let Some(fis) = &sel.fis else {
        return Err(bad(format!(
            "{} has no ANFIS to write as .fis",
            sel.which.name()
        )));
    };
    let g = &sel.gains;
    fis.iter()
        .enumerate()
        .map(|(f, fis)| fis.scaled(&[g[3 * f] as f64, g[3 * f + 1] as f64], g[3 * f + 2] as f64))
        .collect()
}

fn gains_lines(gains: &Gains) -> Vec<String> {
    FAMILIES
        .iter()
        .enumerate()
        .map(|(f, name)| {
            format!(
                "scaling {name}: Ge {} Gd {} Gu {}",
                gains[3 * f],
                gains[3 * f + 1],
                gains[3 * f + 2]
            )
        })
        .collect()
}

fn pid_lines(fp: &FlightParams) -> Vec<String> {
    CHANNELS
        .iter()
        .enumerate()
        .map(|(ch, name)| {
            let [kp, ki, kd, _] = fp.pid[ch];
            let mode = ["PID", "ANFIS", "ANFIS+I"]
                .get(fp.mode[ch] as usize)
                .unwrap_or(&"?");
            format!("channel {name}: {mode}; kp {kp} ki {ki} kd {kd}")
        })
        .collect()
}

/// The exported controller is the paper cascade with the paper's ω²
/// mixer at one rate: a config on another vehicle's path is refused.
fn paper_vehicle_only(cfg: &Config) -> Result<()> {
    if cfg.paper_plant().is_some() {
        return Ok(());
    }
    let what = match &cfg.airframe {
        Some(a) => format!("airframe {}", a.name),
        None => "loops at their own rates".to_string(),
    };
    Err(bad(format!(
        "export writes the paper cascade with the paper's ω² mixer at one rate; this config flies {what}, whose firmware cascade and parameter file export does not write yet"
    )))
}

/// The controller `which` from a config and, for the ANFIS ones, a
/// directory of trained families (`train-controllers --out`; none: trained
/// here on the config's PID flight). Scaling gains: the config's [scaling].
pub fn from_config(cfg: Config, fis_dir: Option<&Path>, which: Controller) -> Result<Selected> {
    if which.is_tuned() {
        return Err(bad(format!(
            "{} is a tuned controller: export it with --from a tune output directory",
            which.name()
        )));
    }
    paper_vehicle_only(&cfg)?;
    let c = which;
    let fam = match (c.has_anfis(), fis_dir) {
        (false, _) => None,
        (true, Some(d)) => Some(
            Families::load_dir(d)
                .with_context(|| format!("loading the ANFIS from {}", d.display()))?,
        ),
        (true, None) => Some(Families::train(&cfg)?),
    };
    let fp = flight_params(&cfg, c, fam.as_ref())?;
    let gains = config_gains(&cfg, c);
    let mut about = vec![format!(
        "controller {} from the config{}",
        which.name(),
        if fis_dir.is_some() {
            " and the ANFIS of --fis-dir"
        } else {
            ""
        }
    )];
    about.extend(pid_lines(&fp));
    about.extend(gains_lines(&gains));
    let fis = fam.map(|f| f.fis.to_vec());
    Ok(select(cfg, which, fp, gains, fis, about))
}

/// The controller `which` as `tune` left it in `dir`; `config` replaces
/// the directory's config.toml (for outputs written before it was saved).
pub fn from_tune_output(dir: &Path, which: Controller, config: Option<Config>) -> Result<Selected> {
    if !dir.is_dir() {
        return Err(bad(format!("{}: no such directory", dir.display())));
    }
    let results = read_json(dir, "results.json")?;
    if results.get("paper").is_none() || results.get("gains").is_none() {
        return Err(bad(format!(
            "{}: results.json is not a quadtune tune result",
            dir.display()
        )));
    }
    let cfg = match config {
        Some(c) => c,
        None => {
            let path = dir.join("config.toml");
            if !path.is_file() {
                return Err(bad(format!(
                    "{}: no config.toml (tune writes it); pass --config with the config it was tuned with",
                    dir.display()
                )));
            }
            Config::load(&path)?
        }
    };
    paper_vehicle_only(&cfg)?;
    let fam = Families::load_dir(dir).map_err(|e| bad(format!("{}: {e:#}", dir.display())))?;
    let (fp, gains, recorded_table, fis) = match which.entry().source {
        Source::Config | Source::Results => {
            let gains = if which.entry().source == Source::Results {
                collect(std::array::from_fn(|i| {
                    let key = ["ge", "gd", "gu"][i % 3];
                    number(&results, &["gains", FAMILIES[i / 3], key], "results.json")
                        .map(|v| v as f32)
                }))?
            } else {
                // The comparison flies the untuned ones unscaled.
                UNIT_GAINS
            };
            let fis = which.has_anfis().then(|| fam.fis.to_vec());
            (
                flight_params(&cfg, which, Some(&fam))?,
                gains,
                results["table"][which.name()].clone(),
                fis,
            )
        }
        Source::Spaces => {
            let kind = which
                .entry()
                .tuned_in
                .expect("a controller kept in beyond.json has a space");
            let beyond = read_json(dir, "beyond.json")?;
            let entry = &beyond["spaces"][kind.key()];
            let best: Vec<f64> = entry["best"]
                .as_array()
                .and_then(|a| a.iter().map(Value::as_f64).collect())
                .ok_or_else(|| {
                    bad(format!(
                        "{}: beyond.json has no tuned {} (tune.spaces without \"{}\"?)",
                        dir.display(),
                        which.name(),
                        kind.key()
                    ))
                })?;
            let space = Space::new(kind, &cfg, &fam)?;
            if best.len() != space.dim() {
                return Err(bad(format!(
                    "{}: beyond.json's {} has {} numbers, its space {}",
                    dir.display(),
                    which.name(),
                    best.len(),
                    space.dim()
                )));
            }
            let (gains, ctl) = space.controller(&best)?;
            let mut fp = flight_params(&cfg, space.controller, Some(&fam))?;
            if let Some(c) = ctl {
                fp = c.apply(&fp);
            }
            let fis = which.has_anfis().then(|| space.fis(&best));
            (fp, gains, entry["table"].clone(), fis)
        }
    };
    // The kernel flight of what we are about to export must be the one the
    // directory recorded, bit for bit (both are the kernel's f32 ITAE).
    let mut st = init_state(&fp);
    advance(&fp, &gains, &mut st, fp.n_steps, &mut ());
    let flown = st.itae();
    for (ch, name) in CHANNELS.iter().enumerate() {
        let want = number(&recorded_table, &[name, "itae"], "the recorded table")?;
        if flown[ch].to_bits() != want.to_bits() && !(want.is_nan() && flown[ch].is_nan()) {
            return Err(bad(format!(
                "{}: {} flies {name} ITAE {} here, the directory recorded {want}: its config.toml or ANFIS are not the ones it was tuned with",
                dir.display(),
                which.name(),
                flown[ch]
            )));
        }
    }
    let mut about = vec![
        // Named by what it holds, not where it was read: two exports of one
        // tune from different directories are the same bytes.
        format!(
            "controller {} from a tune output: results.json FNV-1a {:016x}, config fingerprint {}",
            which.name(),
            fnv1a(&std::fs::read(dir.join("results.json"))?),
            crate::tune::fingerprint(&cfg)
        ),
        format!(
            "tuned flight ITAE x {:.6} y {:.6} z {:.6} (s^2 m), psi {:.3e} (s^2 rad); kernel dt {} s",
            flown[0], flown[1], flown[2], flown[5], cfg.sim.dt
        ),
    ];
    about.extend(pid_lines(&fp));
    about.extend(gains_lines(&gains));
    Ok(select(cfg, which, fp, gains, fis, about))
}

fn collect<const N: usize>(a: [Result<f32>; N]) -> Result<[f32; N]> {
    let v: Result<Vec<f32>> = a.into_iter().collect();
    Ok(v?.try_into().expect("N values"))
}
