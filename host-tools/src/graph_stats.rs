//! `host-tools graph`: the skeleton graph's counts and spectra, and its Laplacian positional
//! encoding (computed by [`crate::spectral`]).

use anyhow::{Context, ensure};
use stgt_core::graph::edges::{C_EDGES, CM_EDGES, M_EDGES};
use stgt_core::graph::{
    GraphKind, JOINT_NAMES, JOINTS, JointMatrix, Part, adjacency, graph_lsym, part_adjacency,
    part_lsym, spatial_lsym,
};

use crate::spectral::{laplacian_pe_with_eigenvalues, spectrum_range};

/// The paper's edge counts (Table 1): C and C&M. Its motion set has 18 edges (§IV-C-1).
pub const PAPER_C_EDGES: usize = 55;
/// See [`PAPER_C_EDGES`].
pub const PAPER_CM_EDGES: usize = 73;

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
pub fn parse_edge_set(s: &str) -> anyhow::Result<GraphKind> {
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

/// The `--stats` text.
pub fn stats_report() -> anyhow::Result<String> {
    use std::fmt::Write;
    let mut s = String::new();
    let count = |set| edge_count(&adjacency(set));
    writeln!(s, "joints: {JOINTS}")?;
    writeln!(s, "edges               ours  paper")?;
    writeln!(
        s,
        "  connectivity C    {:>4}  {PAPER_C_EDGES:>5}",
        count(GraphKind::C)
    )?;
    writeln!(
        s,
        "  motion M          {M_EDGES:>4}  {:>5}",
        PAPER_CM_EDGES - PAPER_C_EDGES
    )?;
    writeln!(
        s,
        "  C&M               {:>4}  {PAPER_CM_EDGES:>5}",
        count(GraphKind::CM)
    )?;
    ensure!(
        count(GraphKind::C) == C_EDGES && count(GraphKind::CM) == CM_EDGES,
        "adjacency disagrees with the edge lists"
    );
    writeln!(
        s,
        "parts (the hand wrist points 8 and 29 are shared with the upper limb)"
    )?;
    for part in Part::ALL {
        writeln!(
            s,
            "  {:<11} {:>2} joints, {:>2} C edges, {:>2} C&M edges",
            part.name(),
            part.len(),
            edge_count(&part_adjacency(GraphKind::C, part)),
            edge_count(&part_adjacency(GraphKind::CM, part)),
        )?;
    }
    writeln!(
        s,
        "L_sym eigenvalues (min .. max)     C                     C&M"
    )?;
    for (name, matrix) in spectrum_rows() {
        let (c0, c1) = matrix(GraphKind::C);
        let (m0, m1) = matrix(GraphKind::CM);
        writeln!(
            s,
            "  {name:<22} {c0:>9.6} .. {c1:.6}   {m0:>9.6} .. {m1:.6}"
        )?;
    }
    Ok(s)
}

/// Row name and the eigenvalue range of each `L_sym` the stats report, per edge set.
type SpectrumRow = (String, Box<dyn Fn(GraphKind) -> (f64, f64)>);

fn spectrum_rows() -> Vec<SpectrumRow> {
    let mut rows: Vec<SpectrumRow> = Part::ALL
        .into_iter()
        .map(|part| -> SpectrumRow {
            (
                format!("part {}", part.name()),
                Box::new(move |set| spectrum_range(&part_lsym(set, part), |j| part.contains(j))),
            )
        })
        .collect();
    rows.push((
        "partitioned (eq. 3)".into(),
        Box::new(|set| spectrum_range(&spatial_lsym(set), |_| true)),
    ));
    rows.push((
        "whole graph".into(),
        Box::new(|set| spectrum_range(&graph_lsym(set), |_| true)),
    ));
    rows
}

fn edge_count(a: &JointMatrix) -> usize {
    a.iter().flatten().filter(|&&x| x != 0.0).count() / 2
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stats_name_our_and_the_papers_counts() {
        let s = stats_report().unwrap();
        assert!(s.contains("connectivity C      49     55"), "{s}");
        assert!(s.contains("C&M                 67     73"), "{s}");
        assert!(
            s.contains("left hand   21 joints, 20 C edges, 29 C&M edges"),
            "{s}"
        );
        assert!(
            s.contains("upper limb  10 joints,  9 C edges,  9 C&M edges"),
            "{s}"
        );
    }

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
