//! Links with `link.x` (the mps2-an500 memory map), for this package's binaries only, and seals the
//! files the `stgt-m7-verify` images check (`src/verify.rs` says which and why).

use std::path::Path;

use stgt_weights::model::FORMAT;
use stgt_weights::signed;

/// RFC 8032 §7.1 TEST 1's secret key: a published test key, never an operator's.
const TEST_KEY: &str = "9d61b19deffd5a60ba844af492ec2cc44449c5697b326919703bac031cae7f60";
/// TEST 2's: the "other key".
const OTHER_KEY: &str = "4ccd089b28ff96da9db6c346ec114e0f5b8a319f35aba624da8cf6ed4fb8a6fb";

fn seed(hex: &str) -> [u8; 32] {
    std::array::from_fn(|i| u8::from_str_radix(&hex[2 * i..2 * i + 2], 16).expect("hex"))
}

fn write(dir: &Path, name: &str, bytes: &[u8]) {
    std::fs::write(dir.join(name), bytes).expect("writing into OUT_DIR");
}

fn bytes_literal(key: &[u8]) -> String {
    let bytes: Vec<String> = key.iter().map(|b| format!("{b:#04x}")).collect();
    format!("[{}]", bytes.join(", "))
}

fn main() {
    let here = std::env::var("CARGO_MANIFEST_DIR").unwrap_or_else(|_| ".".to_string());
    println!("cargo:rustc-link-search={here}");
    println!("cargo:rustc-link-arg-bins=-Tlink.x");
    println!("cargo:rerun-if-changed=link.x");
    println!("cargo:rerun-if-changed=build.rs");

    let model_path = Path::new(&here).join("../../models/default.stgt");
    println!("cargo:rerun-if-changed={}", model_path.display());
    let out = std::env::var("OUT_DIR").expect("cargo sets OUT_DIR");
    let out = Path::new(&out);
    let model = std::fs::read(&model_path).expect("reading models/default.stgt");
    let (test, other) = (seed(TEST_KEY), seed(OTHER_KEY));
    let seal = |file: &[u8], key: &[u8; 32], version: u32| {
        signed::seal(file, &FORMAT, key, version).expect("sealing the default model")
    };
    let good = seal(&model, &test, 2);
    let mut changed = good.clone();
    let header = stgt_weights::envelope::HEADER_LEN;
    let payload_end = good.len() - stgt_weights::envelope::SEAL_LEN;
    changed[header + 1000] ^= 0x10;
    let crc = stgt_weights::envelope::crc32(&changed[header..payload_end]);
    changed[10..14].copy_from_slice(&crc.to_le_bytes());
    let sample = stgt_weights::ModelFile::sample()
        .to_bytes()
        .expect("the sample model");
    write(out, "good.stgt", &good);
    write(out, "changed.stgt", &changed);
    write(out, "other-key.stgt", &seal(&model, &other, 3));
    write(out, "older.stgt", &seal(&model, &test, 1));
    write(out, "small.stgt", &seal(&sample, &test, 2));
    let (test_pk, other_pk) = (signed::public_key(&test), signed::public_key(&other));
    write(out, "trusted_key.rs", bytes_literal(&test_pk).as_bytes());
    // The ids as literals, so the baseline image does not link SHA-512 to compute them.
    let id = |pk: &[u8; 32]| bytes_literal(&signed::KeyId::of(pk).0);
    write(out, "trusted_key_id.rs", id(&test_pk).as_bytes());
    write(out, "other_key_id.rs", id(&other_pk).as_bytes());
}
