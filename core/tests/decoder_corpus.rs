//! Every committed input of the `decoder` fuzz target (`fuzz/corpus/decoder/`: seeds, and any crash
//! saved there) decoded by the target's own driver, so a crash the fuzzer found stays fixed in
//! the normal suite.

use std::path::Path;

#[path = "../../fuzz/drivers/decoder.rs"]
mod driver;

use driver::Outcome;

#[test]
fn every_committed_decoder_input_decodes_or_is_refused() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let bytes = std::fs::read(root.join("models/default.stgt")).unwrap();
    let bundled = stgt_weights::ModelView::parse(&bytes).unwrap();
    let mut inputs: Vec<_> = std::fs::read_dir(root.join("fuzz/corpus/decoder"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    inputs.sort();
    let mut tiny_models = 0;
    for p in &inputs {
        let outcome = driver::run(&std::fs::read(p).unwrap(), &bundled);
        let name = p.file_name().unwrap().to_string_lossy();
        // The seeds of the five variants must reach frames, or the target would fuzz only the
        // parser's refusals.
        if name.starts_with("tiny-") {
            assert!(
                matches!(outcome, Outcome::Decoded(n) if n > 0),
                "{name}: {outcome:?}"
            );
            tiny_models += 1;
        }
        if name == "berlin.bin" {
            assert!(
                matches!(outcome, Outcome::Decoded(n) if n > 0),
                "{outcome:?}"
            );
        }
    }
    assert_eq!(tiny_models, 5, "one tiny model per decoder variant");
}
