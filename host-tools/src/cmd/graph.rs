//! `host-tools graph`: the skeleton graph's counts and spectra, and its Laplacian positional
//! encoding ([`crate::graph_stats`], [`crate::spectral`]).

use anyhow::Context;
use stgt_core::graph::{GraphKind, JOINT_NAMES, JOINTS};

use crate::graph_stats::stats_report;
use crate::spectral::laplacian_pe_with_eigenvalues;

/// Arguments of `host-tools graph`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Print joints, edge counts (ours beside the paper's 55 C / 73 C&M), part sizes and the
    /// eigenvalue ranges of every L_sym. The default when no other flag is given.
    #[arg(long)]
    pub stats: bool,
    /// Print the K smallest non-trivial eigenvectors of the whole-graph normalised Laplacian (the
    /// spatial positional encoding), one row per joint, with their eigenvalues (K in 1..=49).
    #[arg(long, value_name = "K", value_parser = pe_arg)]
    pub pe: Option<usize>,
    /// Edge set for --pe: `c` (connectivity) or `c+m` (connectivity and motion).
    #[arg(long, value_name = "SET", default_value = "c+m", value_parser = parse_edge_set)]
    pub set: GraphKind,
}

/// Parses `c` or `c+m` (as in configs) into an [`GraphKind`].
fn parse_edge_set(s: &str) -> anyhow::Result<GraphKind> {
    GraphKind::ALL
        .into_iter()
        .find(|e| e.name().eq_ignore_ascii_case(s))
        .with_context(|| format!("unknown edge set {s:?}: expected `c` or `c+m`"))
}

/// Parses `--pe K`: the graph has `JOINTS − 1` non-trivial eigenvectors, and 0 prints nothing.
fn pe_arg(s: &str) -> Result<usize, String> {
    let k: usize = s.parse().map_err(|e| format!("{s:?}: {e}"))?;
    if (1..JOINTS).contains(&k) {
        Ok(k)
    } else {
        Err(format!("{k} is outside 1..={}", JOINTS - 1))
    }
}

/// Runs the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    if args.stats || args.pe.is_none() {
        print!("{}", stats_report()?);
    }
    if let Some(k) = args.pe {
        let pe = laplacian_pe_with_eigenvalues(args.set, k)?;
        println!(
            "Laplacian PE, edge set {}: {k} smallest non-trivial eigenvectors of the whole-graph L_sym",
            args.set.name()
        );
        print!("{:>14}", "eigenvalue");
        for (l, _) in &pe {
            print!(" {l:>8.5}");
        }
        println!();
        for (j, name) in JOINT_NAMES.iter().enumerate() {
            print!("{j:>2} {name:<11}");
            for (_, v) in &pe {
                print!(" {:>8.5}", v[j]);
            }
            println!();
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pe_counts_parse_within_the_non_trivial_eigenvectors() {
        assert_eq!(pe_arg("0").unwrap_err(), "0 is outside 1..=49");
        assert_eq!(pe_arg("50").unwrap_err(), "50 is outside 1..=49");
        assert_eq!(pe_arg("49"), Ok(49));
    }

    #[test]
    fn edge_set_names_parse() {
        assert_eq!(parse_edge_set("c").unwrap(), GraphKind::C);
        assert_eq!(parse_edge_set("C+M").unwrap(), GraphKind::CM);
        assert!(parse_edge_set("m").is_err());
    }
}
