//! `quadtune export`: a tuned controller as C99 source, a JSON parameter
//! file or MATLAB .fis files (see `crate::export`).

use crate::controllers::{Controller, Export};
use crate::export::{c_source, from_config, from_tune_output, params_file, Selected};
use crate::fsutil::{ensure_dir, write_atomic};
use anyhow::Result;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct ExportArgs {
    /// A `tune` output directory (its config.toml, ANFIS, results.json, beyond.json).
    #[arg(long, value_name = "OUT", conflicts_with = "fis_dir")]
    pub from: Option<PathBuf>,
    /// The config: without --from, the controller's (the embedded defaults
    /// when absent); with --from, instead of OUT/config.toml.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Without --from: the trained ANFIS (`train-controllers --out`); none:
    /// trained here on the config's PID flight.
    #[arg(long, value_name = "DIR")]
    pub fis_dir: Option<PathBuf>,
    /// Which controller.
    #[arg(long, value_enum, default_value_t = Controller::PsoAnfisI)]
    pub controller: Controller,
    #[arg(long, value_enum, default_value_t = Export::C)]
    pub format: Export,
    /// Directory for the files (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// With `--format crazyflie|px4 --from OUT`: the robust swarm's gains
    /// instead of the nominal swarm's.
    #[arg(long)]
    pub robust: bool,
}

pub fn run(a: ExportArgs) -> Result<()> {
    if !a.controller.entry().exports.contains(&a.format) {
        let why = match a.format {
            Export::Fis => "no ANFIS to write as .fis".to_string(),
            other => format!("no {other} export"),
        };
        return Err(crate::error::bad(format!(
            "{} has {why}",
            a.controller.name()
        )));
    }
    let cfg = match &a.config {
        Some(p) => Some(crate::config::Config::load(p).map_err(crate::error::bad_input)?),
        None => None,
    };
    if matches!(a.format, Export::Crazyflie | Export::Px4) {
        return firmware(&a, cfg);
    }
    let sel = match &a.from {
        Some(dir) => from_tune_output(dir, a.controller, cfg)?,
        None => from_config(cfg.unwrap_or_default(), a.fis_dir.as_deref(), a.controller)?,
    };
    ensure_dir(&a.out)?;
    let written = write(&sel, a.format, &a.out)?;
    for f in written {
        super::output::out(&format!("{}\n", a.out.join(f).display()));
    }
    Ok(())
}

/// A firmware's parameter files — the Crazyflie's cflib file and script,
/// PX4's QGroundControl file and shell lines: a firmware tune's tuned
/// values (`--from`), or the config's (`crazyflie`, `px4`).
fn firmware(a: &ExportArgs, cfg: Option<crate::config::Config>) -> Result<()> {
    use crate::export::{cflib, qgc};
    let what = if a.format == Export::Px4 {
        "PX4"
    } else {
        "Crazyflie"
    };
    let (values, about) = match (&a.from, a.controller.is_tuned()) {
        (Some(dir), true) => {
            let (v, key) = cflib::tuned_values(dir, a.robust)?;
            (v, format!("{key} tuned by quadtune ({})", dir.display()))
        }
        (None, false) => {
            let cfg = cfg.unwrap_or_default();
            let v = if a.format == Export::Px4 {
                qgc::config_values(&cfg)
            } else {
                cflib::config_values(&cfg)
            };
            (v, format!("the config's {what} parameters (quadtune)"))
        }
        (Some(_), false) => {
            return Err(crate::error::bad(format!(
                "{} is untuned: export it without --from (the config's values)",
                a.controller.name()
            )))
        }
        (None, true) => {
            return Err(crate::error::bad(format!(
                "{} is tuned: name the tune output with --from OUT",
                a.controller.name()
            )))
        }
    };
    ensure_dir(&a.out)?;
    let files = if a.format == Export::Px4 {
        let params = qgc::params_file(&values, &about)?;
        let shell = qgc::shell_script(&values, &about)?;
        write_atomic(&a.out.join(qgc::SHELL_FILE), shell.as_bytes())?;
        write_atomic(&a.out.join(qgc::PARAMS_FILE), params.as_bytes())?;
        [qgc::PARAMS_FILE, qgc::SHELL_FILE]
    } else {
        let text = cflib::params_yaml(&values, &about)?;
        write_atomic(
            &a.out.join(cflib::SCRIPT_FILE),
            cflib::store_script().as_bytes(),
        )?;
        write_atomic(&a.out.join(cflib::PARAMS_FILE), text.as_bytes())?;
        [cflib::PARAMS_FILE, cflib::SCRIPT_FILE]
    };
    for f in files {
        super::output::out(&format!("{}\n", a.out.join(f).display()));
    }
    Ok(())
}

fn write(sel: &Selected, format: Export, out: &std::path::Path) -> Result<Vec<String>> {
    match format {
        Export::C => {
            let about = c_source::About {
                title: format!("the {} controller tuned by quadtune", sel.which.name()),
                lines: sel.about.clone(),
            };
            let (h, c) = c_source::render(&sel.params, &about)?;
            // The header last: a reader that finds it finds the source too.
            write_atomic(&out.join("quadtune_controller.c"), c.as_bytes())?;
            write_atomic(&out.join("quadtune_controller.h"), h.as_bytes())?;
            Ok(vec![
                "quadtune_controller.h".into(),
                "quadtune_controller.c".into(),
            ])
        }
        Export::Json => {
            let text = params_file::to_json(&sel.params, sel.which.name(), &sel.about)?;
            write_atomic(&out.join("quadtune_controller.json"), text.as_bytes())?;
            Ok(vec!["quadtune_controller.json".into()])
        }
        Export::Fis => {
            let fis = crate::export::source::scaled_fis(sel)?;
            let mut names = Vec::new();
            for (fam, f) in crate::channels::FAMILIES.iter().zip(fis) {
                let name = format!("{fam}.fis");
                crate::anfis::fis_file::save(&f, &out.join(&name))?;
                names.push(name);
            }
            Ok(names)
        }
        Export::Crazyflie | Export::Px4 => unreachable!("written by firmware()"),
    }
}
