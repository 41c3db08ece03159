//! Placeholder until this command lands.

/// Subcommands (none yet).
#[derive(Debug, clap::Subcommand)]
pub enum Command {}

/// Not available yet.
pub fn run(command: Command) -> anyhow::Result<()> {
    match command {}
}
