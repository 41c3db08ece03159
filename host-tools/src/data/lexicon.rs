//! The spoken-to-signed fingerspelling lexicon: `data.csv` (path, spoken_language, signed_language,
//! start, end, words, glosses, priority) beside one `.pose` clip per letter and language.
//!
//! Letters are named as the lexicon names them: for German (gsg) `A`–`Z` in upper case and the
//! umlauts and ß in lower case (`ä`, `ö`, `ü`, `ß`). [`Lexicon::spell`] matches each character of a
//! word exactly, then upper-cased, then lower-cased, so `Köln`, `KÖLN` and `Gießen` all spell.

use anyhow::{Context, Result, bail};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One letter's clip.
#[derive(Debug, Clone, PartialEq)]
pub struct Clip {
    /// The letter as data.csv names it.
    pub letter: String,
    /// Path relative to the lexicon directory.
    pub path: PathBuf,
    /// data.csv priority (lower wins when a letter has several clips).
    pub priority: i64,
}

/// The clips of one signed language.
#[derive(Debug, Clone)]
pub struct Lexicon {
    /// The lexicon directory (holding data.csv).
    pub dir: PathBuf,
    /// Signed-language code, e.g. `gsg`.
    pub language: String,
    /// Letter → clip.
    pub clips: BTreeMap<String, Clip>,
}

impl Lexicon {
    /// Read `dir/data.csv` and keep the rows of `language`.
    pub fn open(dir: &Path, language: &str) -> Result<Lexicon> {
        let csv = dir.join("data.csv");
        let text = std::fs::read_to_string(&csv).with_context(|| {
            format!(
                "reading {} (run `host-tools data fetch` first, or pass --lexicon)",
                csv.display()
            )
        })?;
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
        let col = |name: &str| {
            header
                .iter()
                .position(|h| *h == name)
                .with_context(|| format!("{} has no column {name}", csv.display()))
        };
        let (c_path, c_lang, c_gloss, c_prio) = (
            col("path")?,
            col("signed_language")?,
            col("glosses")?,
            col("priority")?,
        );
        let mut clips: BTreeMap<String, Clip> = BTreeMap::new();
        for (i, line) in lines.enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            // data.csv has no quoted fields; a row with another width is a format change.
            let f: Vec<&str> = line.split(',').collect();
            if f.len() != header.len() {
                bail!(
                    "{} line {}: {} fields, expected {}",
                    csv.display(),
                    i + 2,
                    f.len(),
                    header.len()
                );
            }
            if f[c_lang] != language {
                continue;
            }
            let priority = f[c_prio].trim().parse().unwrap_or(0);
            let clip = Clip {
                letter: f[c_gloss].to_string(),
                path: PathBuf::from(f[c_path]),
                priority,
            };
            let better = clips
                .get(&clip.letter)
                .is_none_or(|old| clip.priority < old.priority);
            if better {
                clips.insert(clip.letter.clone(), clip);
            }
        }
        if clips.is_empty() {
            bail!(
                "{} has no clips for signed language {language:?}",
                csv.display()
            );
        }
        Ok(Lexicon {
            dir: dir.to_path_buf(),
            language: language.to_string(),
            clips,
        })
    }

    /// The lexicon letters spelling `word`, or the first character that has no clip.
    pub fn spell(&self, word: &str) -> Result<Vec<String>, char> {
        word.chars()
            .map(|ch| {
                let exact = ch.to_string();
                [exact.clone(), exact.to_uppercase(), exact.to_lowercase()]
                    .into_iter()
                    .find(|k| self.clips.contains_key(k))
                    .ok_or(ch)
            })
            .collect()
    }

    /// Full path of a letter's clip.
    pub fn clip_path(&self, letter: &str) -> Option<PathBuf> {
        self.clips.get(letter).map(|c| self.dir.join(&c.path))
    }
}

/// The gloss token of a lexicon letter: upper case where that is one character (`ä` → `Ä`),
/// the letter itself otherwise (`ß`, whose upper case is `SS`).
pub fn gloss(letter: &str) -> String {
    let up = letter.to_uppercase();
    if up.chars().count() == letter.chars().count() {
        up
    } else {
        letter.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spelling_matches_the_lexicons_letter_names() {
        let mut clips = BTreeMap::new();
        for l in ["A", "B", "K", "L", "N", "ö", "ß", "I", "E", "G"] {
            clips.insert(
                l.to_string(),
                Clip {
                    letter: l.into(),
                    path: PathBuf::new(),
                    priority: 0,
                },
            );
        }
        let lex = Lexicon {
            dir: PathBuf::new(),
            language: "gsg".into(),
            clips,
        };
        assert_eq!(lex.spell("Köln").unwrap(), ["K", "ö", "L", "N"]);
        assert_eq!(lex.spell("KÖLN").unwrap(), ["K", "ö", "L", "N"]);
        assert_eq!(lex.spell("Gießen").unwrap(), ["G", "I", "E", "ß", "E", "N"]);
        assert_eq!(lex.spell("Bonn"), Err('o'));
        assert_eq!(gloss("ö"), "Ö");
        assert_eq!(gloss("ß"), "ß");
    }
}
