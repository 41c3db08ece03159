//! The skeleton graph's counts and spectra beside the paper's (`host-tools graph --stats`).

use anyhow::ensure;
use stgt_core::graph::edges::{C_EDGES, CM_EDGES, M_EDGES};
use stgt_core::graph::{
    GraphKind, JOINTS, JointMatrix, Part, adjacency, graph_lsym, part_adjacency, part_lsym,
    spatial_lsym,
};

use crate::spectral::spectrum_range;

/// The paper's edge counts (Table 1): C and C&M. Its motion set has 18 edges (§IV-C-1).
pub const PAPER_C_EDGES: usize = 55;
/// See [`PAPER_C_EDGES`].
pub const PAPER_CM_EDGES: usize = 73;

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
}
