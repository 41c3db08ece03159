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

/// Arguments of `keygen`.
#[derive(Debug, clap::Args)]
pub struct KeygenArgs {
    /// Path of the key without extension: writes OUT.key (secret, mode 0600) and OUT.pub.
    #[arg(long)]
    pub out: PathBuf,
}

/// Arguments of `seal`.
#[derive(Debug, clap::Args)]
pub struct SealArgs {
    /// The model (`.stgt`) or avatar (`.stga`) file to seal; a sealed one is sealed anew.
    pub file: PathBuf,
    /// The signing key (`keygen`'s `.key` file).
    #[arg(long)]
    pub key: PathBuf,
    /// Content version, monotonic per file kind: a device refuses any file older than the one it
    /// runs.
    #[arg(long)]
    pub content_version: u32,
    /// Where to write the sealed file.
    #[arg(long)]
    pub out: PathBuf,
}

/// Arguments of `verify`.
#[derive(Debug, clap::Args)]
pub struct VerifyArgs {
    /// Model or avatar files to check.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// The public key a device trusts (`keygen`'s `.pub` file).
    #[arg(long)]
    pub key: PathBuf,
    /// Refuse content versions below this one, as a device running it would.
    #[arg(long, default_value_t = 0)]
    pub min_version: u32,
}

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

/// `keygen --out NAME`.
pub fn keygen(args: KeygenArgs) -> Result<()> {
    let (secret, public) = (
        with_extension(&args.out, ".key"),
        with_extension(&args.out, ".pub"),
    );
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
    println!(
        "key {}: secret in {} (mode 0600), public key in {}",
        KeyId::of(&pk),
        secret.display(),
        public.display()
    );
    println!(
        "build a device that trusts it with STGT_TRUSTED_KEY=$(cat {})",
        public.display()
    );
    Ok(())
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
fn read_public(path: &Path) -> Result<[u8; PUBLIC_KEY_LEN]> {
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

/// `seal FILE --key K.key --content-version N --out OUT`.
pub fn seal(args: SealArgs) -> Result<()> {
    output::check_outputs(&[&args.out], &[&args.file, &args.key])?;
    let seed = read_secret(&args.key)?;
    let bytes =
        std::fs::read(&args.file).with_context(|| format!("reading {}", args.file.display()))?;
    let (format, kind) = format_of(&bytes, &args.file)?;
    let sealed = signed::seal(&bytes, &format, &seed, args.content_version)
        .with_context(|| format!("{} cannot be sealed", args.file.display()))?;
    // Checked back before writing: what was signed verifies under its own key.
    let pk = signed::public_key(&seed);
    signed::verify(&sealed, &format, &Trust::key(pk))
        .context("the sealed file does not verify (a bug: please report it)")?;
    output::create_parent(&args.out)?;
    output::write_atomic(&args.out, &sealed)?;
    println!(
        "sealed {} {} as {}: content version {}, key {}, {} bytes",
        kind,
        args.file.display(),
        args.out.display(),
        args.content_version,
        KeyId::of(&pk),
        sealed.len()
    );
    Ok(())
}

/// `verify FILE... --key K.pub [--min-version N]`: a line per file; an error if any is refused.
pub fn verify(args: VerifyArgs) -> Result<()> {
    let pk = read_public(&args.key)?;
    let trust = Trust::key(pk).at_least(args.min_version);
    let mut refused = 0;
    for path in &args.files {
        let line = std::fs::read(path)
            .with_context(|| format!("reading {}", path.display()))
            .and_then(|bytes| {
                let (format, kind) = format_of(&bytes, path)?;
                let v = signed::verify(&bytes, &format, &trust)?;
                Ok((kind, v))
            });
        match line {
            Ok((
                kind,
                Verified::Signed {
                    key_id,
                    content_version,
                },
            )) => println!(
                "{}: {kind}, signed by key {key_id}, content version {content_version}: loads",
                path.display()
            ),
            // A keyed policy never answers this; counted as refused all the same.
            Ok((kind, Verified::Unverified)) => {
                refused += 1;
                println!("{}: {kind}, not verified", path.display());
            }
            Err(e) => {
                refused += 1;
                println!("{}: {e:#}", path.display());
            }
        }
    }
    anyhow::ensure!(
        refused == 0,
        "{refused} of {} files would be refused by a device trusting key {}",
        args.files.len(),
        KeyId::of(&pk)
    );
    Ok(())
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
