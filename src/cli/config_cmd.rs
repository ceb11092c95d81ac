//! `quadtune config`: print the embedded defaults, or a checked, merged file.

use super::options::ConfigOpt;
use anyhow::Result;

#[derive(Debug, clap::Args)]
pub struct ConfigArgs {
    #[command(flatten)]
    pub config: ConfigOpt,
    /// Print the reference of every key of the embedded defaults (markdown:
    /// default, unit, meaning; docs/config.md) instead of the TOML.
    #[arg(long, conflicts_with = "config")]
    pub reference: bool,
}

pub fn run(a: ConfigArgs) -> Result<()> {
    if a.reference {
        super::output::out(&crate::config::reference::markdown(
            crate::config::DEFAULT_TOML,
        ));
        return Ok(());
    }
    let c = &a.config;
    if c.config.is_none() && c.preset.is_none() && c.airframe.is_none() {
        // The commented file itself: the documentation of every value.
        super::output::out(crate::config::DEFAULT_TOML);
    } else {
        // What a file, preset or airframe makes of the defaults.
        super::output::out(&c.load()?.to_toml());
    }
    Ok(())
}
