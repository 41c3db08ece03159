//! Placeholder until this command lands.

/// Arguments (none yet).
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Not available yet.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("this command is not built yet")
}
