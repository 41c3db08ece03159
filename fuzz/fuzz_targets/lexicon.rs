//! The fingerspelling lexicon reader (`data.csv` of the spoken-to-signed wheel, which `data build`
//! reads): arbitrary bytes as `data.csv` in a scratch folder, then `Lexicon::open_all`, then, for a
//! lexicon it accepts, spelling the rest of the input in every language and resolving each letter's
//! clip. Never a panic; every clip path stays inside the lexicon folder (a row naming `/etc/...` or
//! `../` is refused, never opened).
//! Memory: the CSV text (`-rss_limit_mb=512 -malloc_limit_mb=64`).
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use host_tools::data::lexicon::Lexicon;
use libfuzzer_sys::fuzz_target;

fn dir() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("stgt-fuzz-lexicon-{}", std::process::id()));
        std::fs::create_dir_all(&d).expect("a scratch directory");
        d
    })
}

fuzz_target!(|data: &[u8]| {
    // data.csv, then (after the first NUL) the words to spell.
    let (csv, words) = match data.iter().position(|&b| b == 0) {
        Some(i) => (&data[..i], &data[i + 1..]),
        None => (data, &[][..]),
    };
    let d = dir();
    std::fs::write(d.join("data.csv"), csv).expect("scratch writes");
    let Ok(all) = Lexicon::open_all(d) else {
        return;
    };
    let words = String::from_utf8_lossy(words);
    let root = std::fs::canonicalize(d).expect("the scratch folder");
    for lex in all.values() {
        for word in words.split_whitespace().take(8) {
            let Ok(letters) = lex.spell(word) else {
                continue;
            };
            for l in &letters {
                if let Ok(p) = lex.clip_path(l) {
                    // Resolved lexically: the folder is the scratch one, the path relative inside it.
                    assert!(p.starts_with(d) || p.starts_with(&root), "{}", p.display());
                    assert!(
                        !p.components().any(|c| c == std::path::Component::ParentDir),
                        "{}",
                        p.display()
                    );
                }
            }
        }
    }
});
