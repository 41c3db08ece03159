//! The results as `eval` prints them: a text table, or one JSON object per row.

use std::path::Path;

use super::{Reading, Row};

/// One row as JSON: `method`, `dtw_mje`, `length_error`, `n`, and with back-translation the keys
/// of `python -m stgt_train.recognise score --json` (`ler`, `bleu1`..`bleu4`, `rouge_l`, and
/// `hypotheses`: each word's id → the letters read, joined).
pub(crate) fn row_json(r: &Row) -> serde_json::Value {
    let mut v = serde_json::json!({
        "method": r.method,
        "dtw_mje": r.dtw_mje,
        "length_error": r.length_error,
        "n": r.n,
    });
    if !r.language.is_empty() {
        v["language"] = r.language.clone().into();
    }
    if let Some(b) = &r.backtranslation {
        let s = &b.scores;
        v["ler"] = s.ler.into();
        for (n, x) in s.bleu.iter().enumerate() {
            v[format!("bleu{}", n + 1)] = (*x).into();
        }
        v["rouge_l"] = s.rouge_l.into();
        v["hypotheses"] = b
            .hypotheses
            .iter()
            .map(|(id, h)| (id.clone(), serde_json::Value::from(h.concat())))
            .collect::<serde_json::Map<_, _>>()
            .into();
    }
    v
}

/// The results as a text table.
pub(crate) fn table(rows: &[Row], split: &str, data: &Path) -> String {
    use std::fmt::Write;
    let multi = rows.iter().any(|r| !r.language.is_empty());
    let bt = rows.iter().any(|r| r.backtranslation.is_some());
    let w = rows
        .iter()
        .map(|r| r.method.chars().count())
        .max()
        .unwrap_or(6)
        .max(6)
        + 2;
    let mut s = String::new();
    let _ = writeln!(s, "split {split} of {}", data.display());
    if multi {
        let _ = write!(s, "{:<9}", "language");
    }
    let _ = write!(s, "{:<w$} {:>8} {:>8}", "method", "DTW-MJE", "len err");
    if bt {
        let _ = write!(
            s,
            " {:>6} {:>6} {:>6} {:>6} {:>6} {:>7}",
            "LER", "BLEU-1", "BLEU-2", "BLEU-3", "BLEU-4", "ROUGE-L"
        );
    }
    let _ = writeln!(s, " {:>5}", "n");
    for r in rows {
        if multi {
            let _ = write!(s, "{:<9}", r.language);
        }
        let _ = write!(
            s,
            "{:<w$} {:>8.4} {:>8.2}",
            r.method, r.dtw_mje, r.length_error
        );
        if let Some(Reading { scores: b, .. }) = &r.backtranslation {
            let _ = write!(
                s,
                " {:>6.3} {:>6.3} {:>6.3} {:>6.3} {:>6.3} {:>7.3}",
                b.ler, b.bleu[0], b.bleu[1], b.bleu[2], b.bleu[3], b.rouge_l
            );
        }
        let _ = writeln!(s, " {:>5}", r.n);
    }
    if bt {
        let _ = writeln!(
            s,
            "DTW-MJE in shoulder widths; len err: mean |predicted − true| frames; LER, BLEU, \
             ROUGE-L of the recogniser's reading"
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backtranslate::Scores;
    use crate::eval::tests::g;

    #[test]
    fn json_rows_carry_the_backtranslation_keys_only_when_scored() {
        let mut row = Row {
            language: String::new(),
            method: "m".into(),
            dtw_mje: 0.5,
            length_error: 2.0,
            n: 3,
            backtranslation: None,
        };
        let v = row_json(&row);
        assert_eq!(v["length_error"], 2.0);
        assert!(v.get("ler").is_none() && v.get("language").is_none());
        assert!(!table(std::slice::from_ref(&row), "test", Path::new("d")).contains("BLEU-4"));
        row.backtranslation = Some(Reading {
            scores: Scores {
                ler: 0.25,
                bleu: [0.9, 0.8, 0.7, 0.6],
                rouge_l: 0.75,
            },
            hypotheses: vec![("Ulm".into(), g("U L M")), ("Au".into(), vec![])],
        });
        row.language = "ase".into();
        let v = row_json(&row);
        assert_eq!(
            (v["ler"].as_f64(), v["bleu1"].as_f64(), v["bleu4"].as_f64()),
            (Some(0.25), Some(0.9), Some(0.6))
        );
        assert_eq!(
            (v["rouge_l"].as_f64(), &v["language"]),
            (Some(0.75), &serde_json::json!("ase"))
        );
        assert_eq!(v["hypotheses"], serde_json::json!({"Ulm": "ULM", "Au": ""}));
        let t = table(&[row], "test", Path::new("d"));
        let line = t.lines().nth(2).unwrap();
        assert!(line.starts_with("ase      m"), "{t}");
        assert!(
            line.contains(" 0.250  0.900  0.800  0.700  0.600   0.750     3"),
            "{t}"
        );
    }
}
