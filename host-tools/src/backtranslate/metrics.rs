//! Back-translation scores over letter sequences: letter error rate, BLEU-1..4 and ROUGE-L.
//!
//! The same definitions as the PyTorch trainer's `train/stgt_train/metrics.py` (held to it by the
//! fixture `tests/fixtures/backtranslate/cases.json`). A sentence is one word's letters, a corpus
//! the list of hypotheses with one reference each.
//!
//! - **Letter error rate**: Levenshtein distance (unit insertion, deletion, substitution) summed
//!   over the corpus, divided by the summed reference length; it can exceed 1.
//! - **BLEU** (Papineni et al. 2002, eqs. 1–2) at corpus level: clipped n-gram matches and n-gram
//!   counts summed over the corpus before dividing; brevity penalty from the summed hypothesis
//!   length c and reference length r, `BP = 1` if `c > r`, else `exp(1 − r/c)`. BLEU-N is the
//!   cumulative score with uniform weights, `BP · exp(Σ_{n≤N} log pₙ / N)`. No smoothing: an order
//!   with no match, or an empty corpus of hypotheses, scores 0 (sacrebleu's `smooth_method="none"`).
//! - **ROUGE-L** (Lin 2004, §3.1 eqs. 2–4) with β = 1: per sentence `R = LCS/|ref|`,
//!   `P = LCS/|hyp|`, `F = 2RP/(R + P)`, then the mean of F over the corpus; a sentence with no
//!   common letter (an empty hypothesis among them) scores 0.

use std::collections::HashMap;

use anyhow::ensure;

/// Levenshtein distance between two token sequences (unit insert, delete and substitute costs).
pub fn edit_distance<T: PartialEq>(a: &[T], b: &[T]) -> usize {
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, x) in a.iter().enumerate() {
        let mut diag = row[0];
        row[0] = i + 1;
        for (j, y) in b.iter().enumerate() {
            let sub = diag + usize::from(x != y);
            diag = row[j + 1];
            row[j + 1] = sub.min(row[j] + 1).min(diag + 1);
        }
    }
    row[b.len()]
}

/// Length of the longest common subsequence.
pub fn lcs_length<T: PartialEq>(a: &[T], b: &[T]) -> usize {
    let mut prev = vec![0usize; b.len() + 1];
    let mut cur = prev.clone();
    for x in a {
        for (j, y) in b.iter().enumerate() {
            cur[j + 1] = if x == y {
                prev[j] + 1
            } else {
                prev[j + 1].max(cur[j])
            };
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

/// Every score of one corpus.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scores {
    /// Letter error rate.
    pub ler: f64,
    /// BLEU-1..4, index n − 1.
    pub bleu: [f64; 4],
    /// ROUGE-L F-measure.
    pub rouge_l: f64,
}

fn check_pairs(hyps: &[Vec<String>], refs: &[Vec<String>]) -> anyhow::Result<()> {
    ensure!(
        hyps.len() == refs.len(),
        "{} hypotheses for {} references",
        hyps.len(),
        refs.len()
    );
    Ok(())
}

/// Σ edit distance / Σ reference length; an error when the references have no letter.
pub fn letter_error_rate(hyps: &[Vec<String>], refs: &[Vec<String>]) -> anyhow::Result<f64> {
    check_pairs(hyps, refs)?;
    let n: usize = refs.iter().map(Vec::len).sum();
    ensure!(n > 0, "letter error rate of references with no letter");
    let d: usize = hyps
        .iter()
        .zip(refs)
        .map(|(h, r)| edit_distance(h, r))
        .sum();
    Ok(d as f64 / n as f64)
}

fn ngrams(s: &[String], n: usize) -> HashMap<&[String], usize> {
    let mut out = HashMap::new();
    for g in s.windows(n) {
        *out.entry(g).or_insert(0) += 1;
    }
    out
}

/// Corpus BLEU-`max_order` in [0, 1] (module doc); `max_order` must be at least 1.
pub fn bleu(hyps: &[Vec<String>], refs: &[Vec<String>], max_order: usize) -> anyhow::Result<f64> {
    check_pairs(hyps, refs)?;
    ensure!(max_order >= 1, "BLEU order must be at least 1");
    let mut matches = vec![0usize; max_order];
    let mut totals = vec![0usize; max_order];
    let (mut c, mut r) = (0usize, 0usize);
    for (h, rf) in hyps.iter().zip(refs) {
        c += h.len();
        r += rf.len();
        for n in 1..=max_order {
            let rn = ngrams(rf, n);
            matches[n - 1] += ngrams(h, n)
                .iter()
                .map(|(g, &k)| k.min(rn.get(g).copied().unwrap_or(0)))
                .sum::<usize>();
            totals[n - 1] += (h.len() + 1).saturating_sub(n);
        }
    }
    if c == 0 || matches.contains(&0) {
        return Ok(0.0);
    }
    let log_p = matches
        .iter()
        .zip(&totals)
        .map(|(&m, &t)| (m as f64 / t as f64).ln())
        .sum::<f64>()
        / max_order as f64;
    let bp = if c > r {
        1.0
    } else {
        (1.0 - r as f64 / c as f64).exp()
    };
    Ok(bp * log_p.exp())
}

/// Mean sentence ROUGE-L F-measure (β = 1) in [0, 1] (module doc); 0 for an empty corpus.
pub fn rouge_l(hyps: &[Vec<String>], refs: &[Vec<String>]) -> anyhow::Result<f64> {
    check_pairs(hyps, refs)?;
    if hyps.is_empty() {
        return Ok(0.0);
    }
    let total: f64 = hyps
        .iter()
        .zip(refs)
        .map(|(h, r)| {
            let lcs = lcs_length(h, r);
            if lcs == 0 {
                return 0.0;
            }
            let (rec, prec) = (lcs as f64 / r.len() as f64, lcs as f64 / h.len() as f64);
            2.0 * rec * prec / (rec + prec)
        })
        .sum();
    Ok(total / hyps.len() as f64)
}

/// Every score of `hyps` against `refs` (equal lengths, at least one reference letter).
pub fn scores(hyps: &[Vec<String>], refs: &[Vec<String>]) -> anyhow::Result<Scores> {
    Ok(Scores {
        ler: letter_error_rate(hyps, refs)?,
        bleu: [
            bleu(hyps, refs, 1)?,
            bleu(hyps, refs, 2)?,
            bleu(hyps, refs, 3)?,
            bleu(hyps, refs, 4)?,
        ],
        rouge_l: rouge_l(hyps, refs)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const TOL: f64 = 1e-12;

    /// A word's letters, one token per character.
    fn w(s: &str) -> Vec<String> {
        s.chars().map(String::from).collect()
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < TOL
    }

    #[test]
    fn edit_distance_and_lcs_by_hand() {
        assert_eq!(edit_distance(&w("kitten"), &w("sitting")), 3);
        assert_eq!(edit_distance(&w("BONN"), &w("BERN")), 2);
        assert_eq!(edit_distance(&[] as &[String], &w("ULM")), 3);
        assert_eq!(edit_distance(&w("ULM"), &[]), 3);
        assert_eq!(lcs_length(&w("ABCD"), &w("ACBD")), 3);
        assert_eq!(lcs_length(&w("AB"), &w("ABCD")), 2);
        assert_eq!(lcs_length(&w("XYZ"), &w("ABC")), 0);
    }

    #[test]
    fn letter_error_rate_sums_over_the_corpus() {
        // ABCD/ACBD: two substitutions; AB/ABCD: two insertions; (2 + 2) / (4 + 4).
        let (h, r) = (vec![w("ABCD"), w("AB")], vec![w("ACBD"), w("ABCD")]);
        assert!(close(letter_error_rate(&h, &r).unwrap(), 0.5));
        // An error rate can exceed 1: six letters read for a reference of two, no match.
        assert!(close(
            letter_error_rate(&[w("XXXXXX")], &[w("AB")]).unwrap(),
            3.0
        ));
        assert!(letter_error_rate(&[w("A")], &[vec![]]).is_err());
        assert!(letter_error_rate(&[w("A")], &[]).is_err());
    }

    #[test]
    fn bleu_by_hand() {
        // hyp ABCD, ref ABCE: p1 = 3/4, p2 = 2/3 (AB, BC), p3 = 1/2 (ABC), p4 = 0/1; c = r, BP = 1.
        let (h, r) = ([w("ABCD")], [w("ABCE")]);
        assert!(close(bleu(&h, &r, 1).unwrap(), 0.75));
        assert!(close(
            bleu(&h, &r, 2).unwrap(),
            (0.75f64 * 2.0 / 3.0).sqrt()
        ));
        assert!(close(
            bleu(&h, &r, 3).unwrap(),
            (0.75f64 * 2.0 / 3.0 * 0.5).powf(1.0 / 3.0)
        ));
        assert_eq!(bleu(&h, &r, 4).unwrap(), 0.0, "no smoothing");
        assert!(bleu(&h, &r, 0).is_err());
    }

    #[test]
    fn bleu_brevity_penalty_clipping_and_corpus_counts() {
        // Every n-gram of AB is in ABCD, but c = 2 < r = 4: BP = exp(1 − 4/2).
        assert!(close(
            bleu(&[w("AB")], &[w("ABCD")], 2).unwrap(),
            (-1.0f64).exp()
        ));
        // AAAA against AB: the unigram A counts at most once; c > r so BP = 1.
        assert!(close(bleu(&[w("AAAA")], &[w("AB")], 1).unwrap(), 0.25));
        // Counts summed before dividing: p1 = (3+2)/(4+2), p2 = (2+1)/(3+1), BP = exp(1 − 8/6).
        let (h, r) = ([w("ABCD"), w("AB")], [w("ABCE"), w("ABCD")]);
        let bp = (1.0f64 - 8.0 / 6.0).exp();
        assert!(close(bleu(&h, &r, 1).unwrap(), bp * 5.0 / 6.0));
        assert!(close(
            bleu(&h, &r, 2).unwrap(),
            bp * (5.0f64 / 6.0 * 3.0 / 4.0).sqrt()
        ));
        // Nothing read at all: 0, not a division by zero.
        assert_eq!(bleu(&[vec![]], &[w("AB")], 1).unwrap(), 0.0);
    }

    #[test]
    fn rouge_l_by_hand() {
        // ABCD/ACBD: LCS 3, R = P = 3/4. AB/ABCD: LCS 2, R = 1/2, P = 1, F1 = 2/3.
        let (h, r) = ([w("ABCD"), w("AB")], [w("ACBD"), w("ABCD")]);
        assert!(close(rouge_l(&h, &r).unwrap(), (0.75 + 2.0 / 3.0) / 2.0));
        assert_eq!(rouge_l(&[vec![]], &[w("AB")]).unwrap(), 0.0);
        assert_eq!(rouge_l(&[], &[]).unwrap(), 0.0);
    }

    #[test]
    fn multi_character_letters_are_one_token() {
        // SCH is one letter: one substitution in two letters, not one in four characters.
        let h = vec!["SCH".to_string(), "A".to_string()];
        let r = vec!["S".to_string(), "A".to_string()];
        assert!(close(
            letter_error_rate(std::slice::from_ref(&h), std::slice::from_ref(&r)).unwrap(),
            0.5
        ));
        assert!(close(bleu(&[h], &[r], 1).unwrap(), 0.5));
    }
}
