//! The signature check a device runs before it parses a model (`stgt_weights::signed::verify`),
//! counted on the Cortex-M7: the bundled default model sealed at content version 2 by a test key
//! (RFC 8032 §7.1 TEST 1's, public, never an operator's), and the same model changed after sealing
//! (one payload byte, CRC mended), sealed by another key (TEST 2's) and sealed at version 1. All
//! four files are made by `build.rs` with `host-tools seal`'s code and lie in flash.
//!
//! With `VERIFY` false the image frames the same files (magic, lengths, CRC) and skips the
//! signature: the difference in code size between the two images is the verifier's flash.

use core::fmt::Write;

use crate::cm::{self, Semihost};
use stgt_weights::envelope;
use stgt_weights::signed::{self, Trust};
use stgt_weights::{Error, model};

static GOOD: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/good.stgt"));
static CHANGED: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/changed.stgt"));
static OTHER_KEY: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/other-key.stgt"));
static OLDER: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/older.stgt"));
/// The sample model (606 bytes) sealed: the verify's fixed cost, beside the default model's.
static SMALL: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/small.stgt"));
/// The device's key, the integrator's constant.
const TRUSTED: [u8; 32] = include!(concat!(env!("OUT_DIR"), "/trusted_key.rs"));
/// The running version: files below it are rollbacks.
const RUNNING: u32 = 2;
const CALIBRATION: u32 = 1_000_000;

/// Instructions `f` takes (see `counts.rs`: the SysTick under `-icount shift=0`, calibrated).
fn count<R>(ticks_per_2n: u32, f: impl FnOnce() -> R) -> (R, u64) {
    let t0 = cm::systick();
    let r = f();
    let dt = cm::elapsed(t0, cm::systick());
    let n = u64::from(dt) * 2 * u64::from(CALIBRATION) / u64::from(ticks_per_2n.max(1));
    (r, n)
}

/// Checks each file as the device would; the exit status is 0 only if every answer is the
/// expected one.
pub fn run<const VERIFY: bool>() -> i32 {
    cm::systick_start();
    let t0 = cm::systick();
    cm::known_loop(CALIBRATION);
    let cal = cm::elapsed(t0, cm::systick());
    let trust = Trust::key(TRUSTED).at_least(RUNNING);
    let check = |file: &[u8]| -> Result<(), Error> {
        if VERIFY {
            signed::verify(file, &model::FORMAT, &trust).map(drop)
        } else {
            envelope::open_file(file, &model::FORMAT).map(drop)
        }
    };
    let cases: [(&str, &[u8], Result<(), Error>); 5] = [
        ("sealed default model", GOOD, Ok(())),
        ("sealed sample model", SMALL, Ok(())),
        ("changed after sealing", CHANGED, Err(Error::BadSignature)),
        (
            "another key",
            OTHER_KEY,
            Err(Error::WrongKey {
                found: signed::KeyId(include!(concat!(env!("OUT_DIR"), "/other_key_id.rs"))),
                trusted: signed::KeyId(include!(concat!(env!("OUT_DIR"), "/trusted_key_id.rs"))),
            }),
        ),
        (
            "older version",
            OLDER,
            Err(Error::Rollback {
                version: 1,
                minimum: RUNNING,
            }),
        ),
    ];
    let mut out = Semihost;
    let mut failed = false;
    let mut counts = [0u64; 5];
    for (i, (name, file, expected)) in cases.iter().enumerate() {
        let (got, n) = count(cal, || check(file));
        // The baseline only frames: every file frames.
        let expected = if VERIFY { *expected } else { Ok(()) };
        let ok = got == expected;
        failed |= !ok;
        if let Some(c) = counts.get_mut(i) {
            *c = n;
        }
        let _ = match got {
            Ok(()) => writeln!(
                out,
                "stgt-m7-verify: {name} ({} bytes): loads, {n} instructions",
                file.len()
            ),
            Err(e) => writeln!(
                out,
                "stgt-m7-verify: {name} ({} bytes): {e}, {n} instructions",
                file.len()
            ),
        };
        if !ok {
            let _ = writeln!(
                out,
                "stgt-m7-verify: {name}: expected {expected:?}, got {got:?}"
            );
        }
    }
    let [good, small, ..] = counts;
    let _ = writeln!(
        out,
        "stgt-m7-verify counts: verify={VERIFY} model_bytes={} model={good} small_bytes={} small={small}",
        GOOD.len(),
        SMALL.len()
    );
    i32::from(failed)
}
