//! The build's trust policy: the operator's public key is a constant the integrator sets when the
//! firmware is built (`STGT_TRUSTED_KEY`, the 64 hex digits `host-tools keygen` writes to the
//! `.pub` file). A build without it loads any well-framed file and says so on every report.

use stgt_weights::signed::{KeyId, PUBLIC_KEY_LEN, Trust};

/// The public key this build trusts, if it was built with one.
pub const TRUSTED_KEY: Option<[u8; PUBLIC_KEY_LEN]> = match option_env!("STGT_TRUSTED_KEY") {
    Some(hex) => Some(parse_key(hex)),
    None => None,
};

/// The policy files are loaded under.
pub const TRUST: Trust = match TRUSTED_KEY {
    Some(key) => Trust::key(key),
    None => Trust::Unverified,
};

const fn digit(c: u8) -> u8 {
    match c {
        b'0'..=b'9' => c - b'0',
        b'a'..=b'f' => c - b'a' + 10,
        b'A'..=b'F' => c - b'A' + 10,
        _ => panic!("STGT_TRUSTED_KEY must be 64 hex digits (the .pub file of host-tools keygen)"),
    }
}

/// 64 hex digits (surrounding whitespace allowed) to a key; any other text fails the build.
const fn parse_key(text: &str) -> [u8; PUBLIC_KEY_LEN] {
    let b = text.trim_ascii().as_bytes();
    assert!(
        b.len() == 2 * PUBLIC_KEY_LEN,
        "STGT_TRUSTED_KEY must be 64 hex digits (the .pub file of host-tools keygen)"
    );
    let mut key = [0u8; PUBLIC_KEY_LEN];
    let mut i = 0;
    while i < PUBLIC_KEY_LEN {
        key[i] = digit(b[2 * i]) << 4 | digit(b[2 * i + 1]);
        i += 1;
    }
    key
}

/// One line for a report: which key this build trusts, or that it runs unverified.
pub fn describe() -> String {
    match TRUSTED_KEY {
        Some(key) => format!(
            "trust: signed files only, key {} (built with STGT_TRUSTED_KEY)",
            KeyId::of(&key)
        ),
        None => {
            "trust: UNVERIFIED: this build has no trusted key (STGT_TRUSTED_KEY at build time), \
                 so signatures and versions are not checked"
                .to_string()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_key_parses_from_its_pub_file_text() {
        let text = "d75a980182b10ab7d54bfed3c964073a0ee172f3daa62325af021a68f707511a\n";
        let key = parse_key(text);
        assert_eq!(key[0], 0xd7);
        assert_eq!(key[31], 0x1a);
        assert_eq!(parse_key(&text.to_uppercase()), key);
    }

    #[test]
    fn a_build_without_a_key_says_it_runs_unverified() {
        if TRUSTED_KEY.is_none() {
            assert_eq!(TRUST, Trust::Unverified);
            assert!(describe().contains("UNVERIFIED"));
        } else {
            assert!(describe().contains("signed files only"));
        }
    }
}
