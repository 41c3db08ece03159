//! The spoken-to-signed fingerspelling lexicon: `data.csv` (path, spoken_language, signed_language,
//! start, end, words, glosses, priority) beside one `.pose` clip per letter and language.
//!
//! Letters are named as the lexicon names them: for German (gsg) `A`–`Z` in upper case and the
//! umlauts and ß in lower case (`ä`, `ö`, `ü`, `ß`); some alphabets have letters of several
//! characters (`CH`, `ll`, `لا`). [`Lexicon::spell`] matches them case-insensitively, longest first,
//! so `Köln`, `KÖLN` and `Gießen` all spell.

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
        let mut all = Lexicon::open_all(dir)?;
        match all.remove(language) {
            Some(lex) => Ok(lex),
            None => bail!(
                "{} has no clips for signed language {language:?} (it has {})",
                dir.join("data.csv").display(),
                all.keys().cloned().collect::<Vec<_>>().join(", ")
            ),
        }
    }

    /// Read `dir/data.csv`: every signed language's lexicon, by language code.
    pub fn open_all(dir: &Path) -> Result<BTreeMap<String, Lexicon>> {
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
        let mut all: BTreeMap<String, Lexicon> = BTreeMap::new();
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
            let language = f[c_lang];
            let clips = &mut all
                .entry(language.to_string())
                .or_insert_with(|| Lexicon {
                    dir: dir.to_path_buf(),
                    language: language.to_string(),
                    clips: BTreeMap::new(),
                })
                .clips;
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
        if all.is_empty() {
            bail!("{} has no clips", csv.display());
        }
        Ok(all)
    }

    /// The lexicon letters spelling `word` ([`crate::spell::spell_with`]: case-insensitive, longest
    /// letter first), or the first character that has no clip.
    pub fn spell(&self, word: &str) -> Result<Vec<String>, char> {
        let alphabet: Vec<&str> = self.clips.keys().map(String::as_str).collect();
        crate::spell::spell_with(word, &alphabet, &self.language)
            .map(|letters| letters.into_iter().map(str::to_string).collect())
    }

    /// Full path of a letter's clip.
    pub fn clip_path(&self, letter: &str) -> Option<PathBuf> {
        self.clips.get(letter).map(|c| self.dir.join(&c.path))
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
    }
}
