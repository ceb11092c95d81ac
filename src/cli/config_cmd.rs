//! `quadtune config`: print the embedded defaults, or a checked, merged file.

use super::options::ConfigOpt;
use anyhow::Result;

#[derive(Debug, clap::Args)]
pub struct ConfigArgs {
    #[command(flatten)]
    pub config: ConfigOpt,
}

pub fn run(a: ConfigArgs) -> Result<()> {
    match &a.config.config {
        // The commented file itself: the documentation of every value.
        None => super::output::out(crate::config::DEFAULT_TOML),
        Some(_) => super::output::out(&a.config.load()?.to_toml()),
    }
    Ok(())
}
