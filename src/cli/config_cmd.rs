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
    match &a.config.config {
        // The commented file itself: the documentation of every value.
        None => super::output::out(crate::config::DEFAULT_TOML),
        Some(_) => super::output::out(&a.config.load()?.to_toml()),
    }
    Ok(())
}
