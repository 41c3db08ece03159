//! `host-tools keygen`, `seal` and `verify`: the operator's side of signed model and avatar
//! files ([`crate::seal`]).

use std::path::PathBuf;

use anyhow::Result;
use stgt_weights::signed::{KeyId, Trust, Verified};

use crate::seal;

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

/// `keygen --out NAME`.
pub fn keygen(args: KeygenArgs) -> Result<()> {
    let k = seal::generate(&args.out)?;
    println!(
        "key {}: secret in {} (mode 0600), public key in {}",
        k.id,
        k.secret.display(),
        k.public.display()
    );
    println!(
        "build a device that trusts it with STGT_TRUSTED_KEY=$(cat {})",
        k.public.display()
    );
    Ok(())
}

/// `seal FILE --key K.key --content-version N --out OUT`.
pub fn seal(args: SealArgs) -> Result<()> {
    let s = seal::seal_file(&args.file, &args.key, args.content_version, &args.out)?;
    println!(
        "sealed {} {} as {}: content version {}, key {}, {} bytes",
        s.kind,
        args.file.display(),
        args.out.display(),
        args.content_version,
        s.key,
        s.bytes
    );
    Ok(())
}

/// `verify FILE... --key K.pub [--min-version N]`: a line per file; an error if any is refused.
pub fn verify(args: VerifyArgs) -> Result<()> {
    let pk = seal::read_public(&args.key)?;
    let trust = Trust::key(pk).at_least(args.min_version);
    let mut refused = 0;
    for path in &args.files {
        match seal::verify_file(path, &trust) {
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
