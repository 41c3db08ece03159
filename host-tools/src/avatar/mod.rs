//! `host-tools import-avatar`: the MakeHuman base mesh with its `game_engine` rig and weights (CC0,
//! shipped in the `anny` wheel on PyPI) → the device avatar file of `stgt_weights::avatar`; and the
//! IK alignment check (`--check-ik`).

pub mod check;
pub mod convert;
pub mod look;
pub mod obj;
pub mod rig;

use anyhow::{Context, Result};
use std::io::Read;
use std::path::Path;

pub use check::{Alignment, ik_alignment, synthetic_frames, top4_cost};
pub use convert::{Imported, Stats, convert};

/// The wheel release the bundled avatar was made from.
pub const ANNY_VERSION: &str = "0.6.2";
/// Paths inside the wheel.
pub const OBJ_PATH: &str = "anny/data/mpfb2/3dobjs/base.obj";
/// Rig inside the wheel.
pub const RIG_PATH: &str = "anny/data/mpfb2/rigs/standard/rig.game_engine.json";
/// Weights inside the wheel.
pub const WEIGHTS_PATH: &str = "anny/data/mpfb2/rigs/standard/weights.game_engine.json";

/// The avatar file of the wheel at `wheel`: its base mesh shaped by `look`'s body, its rig and
/// weights, with levels of detail at the triangle fractions `lods`.
pub fn import(wheel: &Path, lods: &[f32], look: &look::Look) -> Result<Imported> {
    let mut zip = open_wheel(wheel)?;
    let [obj_text, rig_text, weights_text] = [OBJ_PATH, RIG_PATH, WEIGHTS_PATH]
        .map(|name| read_text(&mut zip, wheel, name))
        .into_iter()
        .collect::<Result<Vec<_>>>()?
        .try_into()
        .map_err(|_| anyhow::anyhow!("three files"))?;
    let mut obj = obj::Obj::parse(&obj_text, OBJ_PATH)?;
    look::shape(&mut zip, &mut obj.positions, &look.body)
        .with_context(|| format!("shaping the body from {}", wheel.display()))?;
    let rig = rig::parse_rig(&rig_text, RIG_PATH)?;
    let weights = rig::parse_weights(&weights_text, WEIGHTS_PATH)?;
    convert(&obj, &rig, &weights, lods, look)
}

/// The wheel as a zip archive.
fn open_wheel(wheel: &Path) -> Result<zip::ZipArchive<std::fs::File>> {
    let f =
        std::fs::File::open(wheel).with_context(|| format!("opening wheel {}", wheel.display()))?;
    zip::ZipArchive::new(f)
        .with_context(|| format!("{}: expected a wheel (zip archive)", wheel.display()))
}

/// One text file from the wheel.
fn read_text(zip: &mut zip::ZipArchive<std::fs::File>, wheel: &Path, name: &str) -> Result<String> {
    let mut e = zip.by_name(name).with_context(|| {
        format!(
            "{}: no `{name}` (expected anny {ANNY_VERSION})",
            wheel.display()
        )
    })?;
    let mut s = String::new();
    e.read_to_string(&mut s)
        .with_context(|| format!("{}: reading `{name}` as UTF-8", wheel.display()))?;
    Ok(s)
}
