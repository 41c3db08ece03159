//! `keygen`, `seal` and `verify`: the operator's side of signed model and avatar files
//! (`stgt_weights::signed`, weights-format/SPEC.md "Sealed files").
//!
//! A key is two files: `NAME.key`, the 32-byte Ed25519 seed as hex, created with mode 0600 and
//! never over an existing file, and `NAME.pub`, the public key as one line of 64 hex digits (what
//! a firmware build takes as `STGT_TRUSTED_KEY`). The secret is never printed, and a `.key` file
//! that others can read is refused, as ssh refuses one.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use stgt_weights::envelope::{Format, MAGIC_AVATAR, MAGIC_MODEL};
use stgt_weights::signed::{self, KeyId, PUBLIC_KEY_LEN, Trust, Verified};

use crate::output;

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// 64 hex digits to 32 bytes.
fn parse_hex32(text: &str) -> Option<[u8; 32]> {
    let t = text.trim();
    if t.len() != 64 || !t.is_ascii() {
        return None;
    }
    let mut out = [0u8; 32];
    for (i, o) in out.iter_mut().enumerate() {
        *o = u8::from_str_radix(&t[2 * i..2 * i + 2], 16).ok()?;
    }
    Some(out)
}

fn with_extension(base: &Path, ext: &str) -> PathBuf {
    let mut s = base.as_os_str().to_owned();
    s.push(ext);
    PathBuf::from(s)
}

/// Creates `path` with `mode`, refusing an existing file, and writes `text`; removes it on failure.
fn create_new(path: &Path, mode: u32, text: &str) -> Result<()> {
    let mut options = std::fs::OpenOptions::new();
    options.write(true).create_new(true);
    #[cfg(unix)]
    std::os::unix::fs::OpenOptionsExt::mode(&mut options, mode);
    #[cfg(not(unix))]
    let _ = mode;
    let mut f = options.open(path).with_context(|| {
        format!(
            "creating {} (an existing key is never overwritten)",
            path.display()
        )
    })?;
    let written = f.write_all(text.as_bytes()).and_then(|()| f.sync_all());
    if let Err(e) = written {
        drop(f);
        let _ = std::fs::remove_file(path);
        return Err(e).with_context(|| format!("writing {}", path.display()));
    }
    Ok(())
}

/// A key pair written by [`generate`].
#[derive(Debug)]
pub struct KeyFiles {
    /// Its public key's id.
    pub id: KeyId,
    /// `NAME.key`, the secret.
    pub secret: PathBuf,
    /// `NAME.pub`, the public key.
    pub public: PathBuf,
}

/// Makes a key pair from the operating system's random source and writes `base.key` and
/// `base.pub`, neither over an existing file (`keygen --out NAME`).
pub fn generate(base: &Path) -> Result<KeyFiles> {
    let (secret, public) = (with_extension(base, ".key"), with_extension(base, ".pub"));
    for p in [&secret, &public] {
        anyhow::ensure!(
            !p.exists(),
            "{} exists: an existing key is never overwritten",
            p.display()
        );
    }
    output::create_parent(&secret)?;
    let mut seed = [0u8; 32];
    getrandom::fill(&mut seed).context("reading the operating system's random source")?;
    let pk = signed::public_key(&seed);
    create_new(
        &secret,
        0o600,
        &format!(
            "# STGT Ed25519 signing key (secret: keep it offline; host-tools seal --key)\n{}\n",
            hex(&seed)
        ),
    )?;
    if let Err(e) = create_new(&public, 0o644, &format!("{}\n", hex(&pk))) {
        let _ = std::fs::remove_file(&secret);
        return Err(e);
    }
    Ok(KeyFiles {
        id: KeyId::of(&pk),
        secret,
        public,
    })
}

/// The seed in a `.key` file, refusing one that others may read.
fn read_secret(path: &Path) -> Result<[u8; 32]> {
    let meta =
        std::fs::metadata(path).with_context(|| format!("reading key {}", path.display()))?;
    anyhow::ensure!(meta.is_file(), "{} is not a regular file", path.display());
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = meta.permissions().mode() & 0o777;
        anyhow::ensure!(
            mode & 0o077 == 0,
            "{} has mode {mode:04o}: a signing key must be readable by its owner only (chmod 600)",
            path.display()
        );
    }
    anyhow::ensure!(
        meta.len() < 4096,
        "{} is not a key file (too large)",
        path.display()
    );
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading key {}", path.display()))?;
    text.lines()
        .map(str::trim)
        .find(|l| !l.is_empty() && !l.starts_with('#'))
        .and_then(parse_hex32)
        .with_context(|| {
            format!(
                "{} is not a signing key (expected 64 hex digits, as keygen writes)",
                path.display()
            )
        })
}

/// The public key in a `.pub` file.
pub fn read_public(path: &Path) -> Result<[u8; PUBLIC_KEY_LEN]> {
    let meta =
        std::fs::metadata(path).with_context(|| format!("reading key {}", path.display()))?;
    anyhow::ensure!(
        meta.is_file() && meta.len() < 4096,
        "{} is not a public key file",
        path.display()
    );
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading key {}", path.display()))?;
    parse_hex32(&text).with_context(|| {
        format!(
            "{} is not a public key (expected one line of 64 hex digits, as keygen writes)",
            path.display()
        )
    })
}

/// The format of `bytes` by its magic, and the name of the kind.
fn format_of(bytes: &[u8], path: &Path) -> Result<(Format, &'static str)> {
    match bytes.get(..4) {
        Some(m) if m == MAGIC_MODEL => Ok((stgt_weights::model::FORMAT, "model")),
        Some(m) if m == MAGIC_AVATAR => Ok((stgt_weights::avatar::FORMAT, "avatar")),
        _ => anyhow::bail!(
            "{} is not an STGT model or avatar file (bad magic)",
            path.display()
        ),
    }
}

/// A file [`seal_file`] wrote.
#[derive(Debug)]
pub struct Sealed {
    /// `model` or `avatar`.
    pub kind: &'static str,
    /// The signing key's id.
    pub key: KeyId,
    /// Size of the sealed file.
    pub bytes: usize,
}

/// Seals `file` with the secret in `key` at `content_version` into `out`, after checking that
/// the result verifies (`seal FILE --key K.key --content-version N --out OUT`).
pub fn seal_file(file: &Path, key: &Path, content_version: u32, out: &Path) -> Result<Sealed> {
    output::check_outputs(&[out], &[file, key])?;
    let seed = read_secret(key)?;
    let bytes = std::fs::read(file).with_context(|| format!("reading {}", file.display()))?;
    let (format, kind) = format_of(&bytes, file)?;
    let sealed = signed::seal(&bytes, &format, &seed, content_version)
        .with_context(|| format!("{} cannot be sealed", file.display()))?;
    // Checked back before writing: what was signed verifies under its own key.
    let pk = signed::public_key(&seed);
    signed::verify(&sealed, &format, &Trust::key(pk))
        .context("the sealed file does not verify (a bug: please report it)")?;
    output::create_parent(out)?;
    output::write_atomic(out, &sealed)?;
    Ok(Sealed {
        kind,
        key: KeyId::of(&pk),
        bytes: sealed.len(),
    })
}

/// Whether a device trusting `trust` would load the file at `path`, and its kind.
pub fn verify_file(path: &Path, trust: &Trust) -> Result<(&'static str, Verified)> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let (format, kind) = format_of(&bytes, path)?;
    Ok((kind, signed::verify(&bytes, &format, trust)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hex_round_trips_and_rejects_what_is_not_a_key() {
        let k: [u8; 32] = std::array::from_fn(|i| i as u8 * 7);
        assert_eq!(parse_hex32(&hex(&k)), Some(k));
        assert_eq!(
            parse_hex32(&format!("  {}\n", hex(&k).to_uppercase())),
            Some(k)
        );
        assert_eq!(parse_hex32(&hex(&k)[1..]), None);
        assert_eq!(parse_hex32(&"zz".repeat(32)), None);
        assert_eq!(parse_hex32(&"é".repeat(32)), None);
    }
}
