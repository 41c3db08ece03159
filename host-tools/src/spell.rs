//! Fingerspelling: a word as the letters of one signed language's alphabet, and the gloss names of
//! a corpus or model that signs several languages.
//!
//! Letters match case-insensitively and longest first, so the alphabets' multi-character letters
//! are one letter each (Spanish `LL`, Swiss German `SCH`, Czech `Ch`, Italian `bb`, Arabic `لا`).
//! A model of one language has the letters as glosses (`A`, `Ö`, `ß`). A model of several has a
//! language token `<ase>` leading every sequence and letters qualified by language (`ase:A`):
//! letters of the same name differ between alphabets (the T of ASL and of DGS are different hand
//! shapes), and the vocabulary then says which letters each language has.

use anyhow::{Result, bail};
use stgt_core::spell::Spelling;

/// The gloss token of a lexicon letter: upper case where that is one character per character
/// (`ä` → `Ä`, `ll` → `LL`), the letter itself otherwise (`ß`, whose upper case is `SS`).
pub fn gloss(letter: &str) -> String {
    let up = letter.to_uppercase();
    if up.chars().count() == letter.chars().count() {
        up
    } else {
        letter.to_string()
    }
}

/// The language token leading every sequence of a multi-language corpus, e.g. `<ase>`.
pub fn language_token(language: &str) -> String {
    format!("<{language}>")
}

/// A letter's gloss in a multi-language corpus, e.g. `ase:A`.
pub fn qualified(language: &str, letter: &str) -> String {
    format!("{language}:{}", gloss(letter))
}

/// A gloss as a reader names the letter: `ase:A` → `A`, `B` → `B`.
pub fn letter_name(gloss: &str) -> &str {
    gloss.split_once(':').map_or(gloss, |(_, l)| l)
}

/// The language of a language token (`<ase>` → `ase`); `None` for a letter or `<pad>`.
pub fn token_language(gloss: &str) -> Option<&str> {
    gloss
        .strip_prefix('<')?
        .strip_suffix('>')
        .filter(|l| *l != "pad")
}

/// The languages a vocabulary has language tokens for, in vocabulary order.
pub fn languages<'a>(vocab: &[&'a str]) -> Vec<&'a str> {
    vocab.iter().filter_map(|g| token_language(g)).collect()
}

/// The letters of `alphabet` spelling `word` (whitespace skipped), longest case-insensitive match
/// first (`stgt_core::spell`, the speller the device runs), or the first character no letter
/// matches.
pub fn spell_with<'a>(
    word: &str,
    alphabet: &[&'a str],
    language: &str,
) -> Result<Vec<&'a str>, char> {
    spell_at(word, alphabet, language).map(|l| l.into_iter().map(|(name, _)| name).collect())
}

/// [`spell_with`], each letter with its first character's position in `word` (from 0).
fn spell_at<'a>(
    word: &str,
    alphabet: &[&'a str],
    language: &str,
) -> Result<Vec<(&'a str, usize)>, char> {
    Spelling::new(word, alphabet.iter().copied(), language)
        .map(|l| l.map(|l| (l.name, l.at)).map_err(|u| u.letter))
        .collect()
}

/// The glosses a model with vocabulary `vocab` signs `word` with: its letters, and for a model of
/// several languages the language token and qualified letters of `language`. Errors name the
/// characters the alphabet lacks, or the languages to choose from.
pub fn glosses_for(word: &str, vocab: &[&str], language: Option<&str>) -> Result<Vec<String>> {
    glosses_at(word, vocab, language).map(|(glosses, _)| glosses)
}

/// [`glosses_for`], and where each letter starts in `word` (characters from 0; the language token
/// has none): what a caption highlights.
pub fn glosses_at(
    word: &str,
    vocab: &[&str],
    language: Option<&str>,
) -> Result<(Vec<String>, Vec<usize>)> {
    let langs = languages(vocab);
    let Some(lang) = language else {
        if !langs.is_empty() {
            bail!(
                "the model signs {} languages: choose one with --language ({})",
                langs.len(),
                langs.join(", ")
            );
        }
        let alphabet: Vec<&str> = vocab
            .iter()
            .copied()
            .filter(|g| !g.starts_with('<'))
            .collect();
        return spell_or_explain(word, &alphabet, "").map(|l| {
            l.into_iter()
                .map(|(name, at)| (name.to_string(), at))
                .unzip()
        });
    };
    if !langs.contains(&lang) {
        if langs.is_empty() {
            bail!(
                "--language {lang}: the model signs one language and has no language tokens; leave --language out"
            );
        }
        let near = nearest(lang, &langs);
        let hint = match near.as_slice() {
            [] => String::new(),
            [one] => format!("; did you mean {one}?"),
            [rest @ .., last] => format!("; did you mean {} or {last}?", rest.join(", ")),
        };
        bail!(
            "--language {}: the model signs {}{hint}",
            excerpt(lang),
            langs.join(", ")
        );
    }
    let prefix = format!("{lang}:");
    let alphabet: Vec<&str> = vocab
        .iter()
        .filter_map(|g| g.strip_prefix(prefix.as_str()))
        .collect();
    let letters = spell_or_explain(word, &alphabet, lang)?;
    let mut out = vec![language_token(lang)];
    out.extend(letters.iter().map(|&(l, _)| qualified(lang, l)));
    Ok((out, letters.into_iter().map(|(_, at)| at).collect()))
}

/// The codes of `langs` closest to a code that is none of them: the same letters in another case,
/// or else those one or two edits away (ISO 639-3 codes differ from the familiar abbreviations by a
/// letter: ASL is `ase`).
fn nearest<'a>(lang: &str, langs: &[&'a str]) -> Vec<&'a str> {
    let lower = lang.to_lowercase();
    let same: Vec<&str> = langs.iter().copied().filter(|l| *l == lower).collect();
    if !same.is_empty() {
        return same;
    }
    let distance = |l: &str| edit_distance(&lower, l);
    let Some(best) = langs.iter().map(|l| distance(l)).min().filter(|&d| d <= 2) else {
        return Vec::new();
    };
    langs
        .iter()
        .copied()
        .filter(|l| distance(l) == best)
        .collect()
}

/// Levenshtein distance over characters.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let above = row[j + 1];
            row[j + 1] = (diagonal + usize::from(ca != cb))
                .min(above + 1)
                .min(row[j] + 1);
            diagonal = above;
        }
    }
    row[b.len()]
}

/// [`spell_with`], every character the alphabet lacks named in one error (`language` is "" for a
/// model of one language).
fn spell_or_explain<'a>(
    word: &str,
    alphabet: &[&'a str],
    language: &str,
) -> Result<Vec<(&'a str, usize)>> {
    let mut unknown: Vec<char> = Vec::new();
    let mut rest = word.to_string();
    loop {
        match spell_at(&rest, alphabet, language) {
            Ok(letters) if unknown.is_empty() => return Ok(letters),
            Ok(_) => break,
            Err(c) => {
                if !unknown.contains(&c) {
                    unknown.push(c);
                }
                rest = rest.replace(c, " ");
            }
        }
    }
    let of = if language.is_empty() {
        String::new()
    } else {
        format!(" {language}")
    };
    let hint = if unknown.iter().any(|c| c.is_numeric()) {
        "; spell numbers as words"
    } else {
        ""
    };
    bail!(
        "{}: the model cannot sign {} (not in its{of} alphabet: {}){hint}",
        excerpt(word),
        unknown
            .iter()
            .map(|u| format!("{:?}", u.to_string()))
            .collect::<Vec<_>>()
            .join(", "),
        alphabet.join(" ")
    )
}

/// `text` quoted for an error line: whole up to 60 characters, else its first 60 and how many
/// more, so a long input cannot flood the terminal.
pub fn excerpt(text: &str) -> String {
    const SHOWN: usize = 60;
    let n = text.chars().count();
    if n <= SHOWN {
        return format!("{text:?}");
    }
    let head: String = text.chars().take(SHOWN).collect();
    format!("{head:?}… ({} more characters)", n - SHOWN)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn single_language_spelling_is_case_insensitive() {
        let gsg = ["A", "B", "E", "G", "I", "K", "L", "N", "ö", "ß"];
        assert_eq!(
            spell_with("Köln", &gsg, "gsg"),
            Ok(vec!["K", "ö", "L", "N"])
        );
        assert_eq!(
            spell_with("KÖLN", &gsg, "gsg"),
            Ok(vec!["K", "ö", "L", "N"])
        );
        assert_eq!(
            spell_with("Gießen", &gsg, "gsg"),
            Ok(vec!["G", "I", "E", "ß", "E", "N"])
        );
        assert_eq!(spell_with("Bonn", &gsg, "gsg"), Err('o'));
        assert_eq!(gloss("ö"), "Ö");
        assert_eq!(gloss("ß"), "ß");
        assert_eq!(gloss("ll"), "LL");
    }

    /// `--language asl` got only the list; the familiar abbreviation is a letter from the code.
    #[test]
    fn a_near_miss_language_code_gets_a_suggestion() {
        let vocab = [
            "<pad>", "<ase>", "<asq>", "<gsg>", "ase:A", "asq:A", "gsg:A",
        ];
        let err = |l: &str| glosses_for("A", &vocab, Some(l)).unwrap_err().to_string();
        assert_eq!(
            err("asl"),
            "--language \"asl\": the model signs ase, asq, gsg; did you mean ase or asq?"
        );
        assert!(
            err("GSG").ends_with("; did you mean gsg?"),
            "{}",
            err("GSG")
        );
        assert!(err("gs").ends_with("; did you mean gsg?"), "{}", err("gs"));
        assert!(
            err("xyzzy").ends_with("signs ase, asq, gsg"),
            "{}",
            err("xyzzy")
        );
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "ab"), 2);
    }

    #[test]
    fn multi_character_letters_match_longest_first() {
        let ssp = ["A", "C", "CH", "E", "I", "L", "LL", "R", "RR", "V"];
        assert_eq!(
            spell_with("Villarreal", &ssp, "ssp"),
            Ok(vec!["V", "I", "LL", "A", "RR", "E", "A", "L"])
        );
        let sgg = ["A", "C", "CH", "E", "H", "N", "S", "SCH", "W", "Z"];
        assert_eq!(
            spell_with("Schwanz", &sgg, "sgg"),
            Ok(vec!["SCH", "W", "A", "N", "Z"])
        );
        let ise = ["A", "B", "bb", "I"];
        assert_eq!(
            spell_with("Abbia", &ise, "ise"),
            Ok(vec!["A", "bb", "I", "A"])
        );
    }

    #[test]
    fn greek_final_sigma_and_turkish_i_fold_to_their_letters() {
        let gss = ["Α", "Ζ", "Ι", "Ν", "Ο", "Σ", "Τ"];
        assert_eq!(
            spell_with("Νιζος", &gss, "gss"),
            Ok(vec!["Ν", "Ι", "Ζ", "Ο", "Σ"])
        );
        let tsm = ["A", "D", "I", "İ", "M", "R", "Y", "Z", "B", "K"];
        assert_eq!(
            spell_with("İzmir", &tsm, "tsm"),
            Ok(vec!["İ", "Z", "M", "İ", "R"])
        );
        assert_eq!(
            spell_with("Diyarbakır", &tsm, "tsm"),
            Ok(vec!["D", "İ", "Y", "A", "R", "B", "A", "K", "I", "R"])
        );
    }

    #[test]
    fn a_multi_language_vocabulary_needs_a_language_and_spells_its_letters() {
        let vocab = [
            "<pad>", "<ase>", "<gsg>", "ase:A", "ase:T", "gsg:A", "gsg:T", "gsg:Ö",
        ];
        assert_eq!(languages(&vocab), ["ase", "gsg"]);
        assert_eq!(
            glosses_for("tat", &vocab, Some("ase")).unwrap(),
            ["<ase>", "ase:T", "ase:A", "ase:T"]
        );
        assert_eq!(
            glosses_for("Töt", &vocab, Some("gsg")).unwrap(),
            ["<gsg>", "gsg:T", "gsg:Ö", "gsg:T"]
        );
        let err = glosses_for("tat", &vocab, None).unwrap_err().to_string();
        assert!(err.contains("--language (ase, gsg)"), "{err}");
        let err = glosses_for("Töt", &vocab, Some("ase"))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("\"ö\"") && err.contains("ase alphabet"),
            "{err}"
        );
        assert!(glosses_for("tat", &vocab, Some("bzs")).is_err());
    }

    #[test]
    fn a_single_language_vocabulary_names_every_missing_character() {
        let vocab = ["<pad>", "A", "B", "E", "R", "L", "I", "N"];
        assert_eq!(
            glosses_for("Berlin", &vocab, None).unwrap(),
            ["B", "E", "R", "L", "I", "N"]
        );
        let err = glosses_for("Gleis 3", &vocab, None)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("\"G\"") && err.contains("\"3\"") && err.contains("numbers"),
            "{err}"
        );
        assert!(glosses_for("Berlin", &vocab, Some("gsg")).is_err());
    }
}
