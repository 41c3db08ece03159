//! The update path's fault matrix (issue 25): the bundled default model and avatar, sealed by an
//! operator key at content versions 1, 2 and 3, installed into A/B slots of simulated flash while
//! the power is cut after every 4 KiB touched and at every byte of the switch record, with bits
//! flipped in the stored files, and with downgraded, foreign, truncated, unsigned and altered files.
//! After each, the device must boot a verified model and avatar, never an older version than it ran.
//!
//! `cargo test --release -p firmware-sim update_fault_matrix -- --nocapture` prints the counts.

use std::collections::BTreeMap;

use stgt_weights::Error;
use stgt_weights::envelope::{HEADER_LEN, SEAL_LEN};
use stgt_weights::signed::{self, KeyId, Trust, Verified};

use crate::update::{
    self, BootError, Flash, Layout, Part, RECORD_LEN, SECTOR, SimFlash, UpdateError,
};

const OPERATOR: [u8; 32] = [0x11; 32];
const OTHER: [u8; 32] = [0x22; 32];

fn model_at(version: u32, seed: &[u8; 32]) -> Vec<u8> {
    signed::seal(crate::MODEL, &stgt_weights::model::FORMAT, seed, version).unwrap()
}

fn avatar_at(version: u32, seed: &[u8; 32]) -> Vec<u8> {
    signed::seal(
        stgt_firmware::avatar::AVATAR,
        &stgt_weights::avatar::FORMAT,
        seed,
        version,
    )
    .unwrap()
}

fn trust() -> Trust {
    Trust::key(signed::public_key(&OPERATOR))
}

fn layout() -> Layout {
    Layout::new(
        crate::MODEL.len() + SEAL_LEN,
        stgt_firmware::avatar::AVATAR.len() + SEAL_LEN,
    )
}

/// The versions a boot came up on, after checking it is verified by the operator's key.
fn booted_versions(flash: &SimFlash, layout: &Layout) -> Result<(u32, u32), BootError> {
    let b = update::boot(flash, layout, &trust())?;
    let id = KeyId::of(&signed::public_key(&OPERATOR));
    for v in b.verified {
        assert!(
            matches!(v, Verified::Signed { key_id, .. } if key_id == id),
            "{v:?}"
        );
    }
    // What booted parses: the device can run it.
    stgt_weights::ModelView::parse(&flash.bytes()[b.model.clone()]).unwrap();
    stgt_weights::avatar::AvatarView::parse(&flash.bytes()[b.avatar.clone()]).unwrap();
    Ok((b.record.model_version, b.record.avatar_version))
}

/// A device provisioned with version 1 and then updated to each version up to `running`.
fn device(layout: &Layout, running: u32) -> SimFlash {
    let mut flash = SimFlash::new(layout.len());
    for v in 1..=running {
        update::install(
            &mut flash,
            layout,
            &trust(),
            &model_at(v, &OPERATOR),
            &avatar_at(v, &OPERATOR),
        )
        .unwrap();
    }
    assert_eq!(booted_versions(&flash, layout), Ok((running, running)));
    flash
}

fn reason(e: &Error) -> &'static str {
    match e {
        Error::Unsigned => "unsigned",
        Error::WrongKey { .. } => "another key",
        Error::BadSignature => "bad signature",
        Error::Rollback { .. } => "older version",
        Error::Truncated { .. } => "truncated",
        Error::CrcMismatch { .. } => "CRC mismatch",
        Error::BadMagic => "bad magic",
        Error::UnsupportedVersion(_) => "unsupported format version",
        Error::TrailingBytes { .. } => "trailing bytes",
        _ => "other",
    }
}

#[derive(Default)]
struct Tally {
    cuts: usize,
    record_cuts: usize,
    restarts: usize,
    came_up: usize,
    on_update: usize,
    downgrade_boots: usize,
    refused: BTreeMap<&'static str, usize>,
}

impl Tally {
    /// Boots `flash`, which ran `running` while `newer` was being installed; the boot must come up
    /// on one of the two. Returns the version it came up on.
    fn restart(&mut self, flash: &SimFlash, layout: &Layout, running: u32, newer: u32) -> u32 {
        self.restarts += 1;
        let (m, a) = booted_versions(flash, layout).expect("every restart comes up");
        assert_eq!(m, a, "model and avatar switch together");
        if m < running {
            self.downgrade_boots += 1;
        }
        assert!(m == running || m == newer, "booted version {m}");
        self.came_up += 1;
        self.on_update += usize::from(m == newer && newer != running);
        m
    }

    /// Installs `model` and `avatar` on `flash`, which runs `running`: the update must be refused
    /// (its reason counted) and the restart come up on `running`.
    fn refused_update(
        &mut self,
        flash: &mut SimFlash,
        layout: &Layout,
        model: &[u8],
        avatar: &[u8],
        running: u32,
    ) {
        let r = update::install(flash, layout, &trust(), model, avatar);
        self.refuse(r);
        self.restart(flash, layout, running, running);
    }

    fn refuse(&mut self, r: Result<update::Record, UpdateError>) {
        match r {
            Err(UpdateError::Refused { error, .. }) => {
                *self.refused.entry(reason(&error)).or_default() += 1;
            }
            other => panic!("expected a refusal, got {other:?}"),
        }
    }
}

/// Power cut after every 4 KiB touched and at every byte of the record, updating `running` to
/// `running + 1`; after each cut the device restarts, then the update is retried without one.
fn cut_everywhere(t: &mut Tally, layout: &Layout, running: u32) {
    let base = device(layout, running);
    let (model, avatar) = (
        model_at(running + 1, &OPERATOR),
        avatar_at(running + 1, &OPERATOR),
    );
    let mut clean = base.clone();
    update::install(&mut clean, layout, &trust(), &model, &avatar).unwrap();
    let total = clean.touched - base.touched;
    // The record is the last write: its sector's erase, then its bytes.
    let record_at = total - RECORD_LEN;
    let mut cuts: Vec<usize> = (1..)
        .map(|k| k * SECTOR)
        .take_while(|&c| c < total)
        .collect();
    cuts.extend((record_at - SECTOR..record_at).step_by(SECTOR / 4));
    cuts.extend(record_at..total);
    cuts.sort_unstable();
    cuts.dedup();
    for cut in cuts {
        let mut flash = base.clone();
        flash.budget = Some(cut);
        let r = update::install(&mut flash, layout, &trust(), &model, &avatar);
        assert_eq!(r, Err(UpdateError::PowerCut), "cut at {cut} of {total}");
        t.cuts += 1;
        t.record_cuts += usize::from(cut >= record_at - SECTOR);
        flash.budget = None;
        // A cut before the record's last byte leaves the old version in charge, unless the bytes
        // it did not write were already what the record needed (erased 0xFF).
        let up = t.restart(&flash, layout, running, running + 1);
        if cut < record_at {
            assert_eq!(up, running, "cut at {cut} before the record");
        }
        // The device is not stuck: the same update goes through on the next try.
        update::install(&mut flash, layout, &trust(), &model, &avatar).unwrap();
        assert_eq!(t.restart(&flash, layout, running, running + 1), running + 1);
    }
}

/// 256 random bits (seeded), each flipped as the update is stored: anywhere in either file, and a
/// quarter of them each in either file's seal.
fn flips(t: &mut Tally, layout: &Layout) {
    let base = device(layout, 1);
    let (model, avatar) = (model_at(2, &OPERATOR), avatar_at(2, &OPERATOR));
    // The update goes to slot 1: (first byte, length) of each file and of each seal.
    let (m, a) = (layout.model[1].start, layout.avatar[1].start);
    let regions = [
        (m, model.len()),
        (a, avatar.len()),
        (m + model.len() - SEAL_LEN, SEAL_LEN),
        (a + avatar.len() - SEAL_LEN, SEAL_LEN),
    ];
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
    for i in 0..256 {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        let (start, len) = regions[i % regions.len()];
        let mut flash = base.clone();
        flash.flips = vec![start * 8 + (state as usize) % (len * 8)];
        t.refused_update(&mut flash, layout, &model, &avatar, 1);
    }
}

/// Files that must be refused whole, each tried on a device running version 2.
fn bad_files(t: &mut Tally, layout: &Layout) {
    let base = device(layout, 2);
    let good_avatar = avatar_at(3, &OPERATOR);
    let mut altered = model_at(3, &OPERATOR);
    // One byte of the payload changed and the CRC mended, as an attacker would.
    altered[HEADER_LEN + 100] ^= 0x40;
    let n = altered.len() - HEADER_LEN - SEAL_LEN;
    let crc = stgt_weights::envelope::crc32(&altered[HEADER_LEN..HEADER_LEN + n]);
    altered[10..14].copy_from_slice(&crc.to_le_bytes());
    let full = model_at(3, &OPERATOR);
    let cases: Vec<(Vec<u8>, Vec<u8>)> = vec![
        (model_at(1, &OPERATOR), avatar_at(1, &OPERATOR)), // downgrade
        (model_at(0, &OPERATOR), good_avatar.clone()),     // downgrade, model only
        (model_at(3, &OPERATOR), avatar_at(1, &OPERATOR)), // downgrade, avatar only
        (model_at(3, &OTHER), good_avatar.clone()),        // another key
        (model_at(3, &OPERATOR), avatar_at(3, &OTHER)),    // another key, avatar only
        (crate::MODEL.to_vec(), good_avatar.clone()),      // unsigned
        (altered, good_avatar.clone()),                    // changed after signing
        (full[..full.len() - 1].to_vec(), good_avatar.clone()), // truncated by a byte
        (full[..full.len() / 2].to_vec(), good_avatar.clone()), // truncated by half
        (full[..10].to_vec(), good_avatar.clone()),        // truncated in the header
    ];
    for (model, avatar) in cases {
        let mut flash = base.clone();
        t.refused_update(&mut flash, layout, &model, &avatar, 2);
    }
}

#[test]
fn update_fault_matrix() {
    let layout = layout();
    let mut t = Tally::default();
    // Both directions: slot 0 → 1 (record copy 1) and slot 1 → 0 (record copy 0).
    cut_everywhere(&mut t, &layout, 1);
    cut_everywhere(&mut t, &layout, 2);
    let cut_restarts = t.restarts;
    flips(&mut t, &layout);
    bad_files(&mut t, &layout);

    println!("update fault matrix (default model + avatar, A/B slots, {SECTOR}-byte sectors):");
    println!(
        "  power cuts tried: {} ({} in the switch record's erase or write)",
        t.cuts, t.record_cuts
    );
    println!(
        "  restarts: {} ({cut_restarts} in the power-cut runs: after each cut, and after the retried \
         update), came up on a verified model and avatar: {} ({} on the update)",
        t.restarts, t.came_up, t.on_update
    );
    println!("  boots of an older version: {}", t.downgrade_boots);
    for (why, n) in &t.refused {
        println!("  refused ({why}): {n}");
    }
    assert_eq!(t.came_up, t.restarts);
    assert_eq!(t.downgrade_boots, 0);
    // Every cut was retried to completion, so at least half the cut restarts came up on the update.
    assert!(t.on_update >= t.cuts);
    for why in [
        "older version",
        "another key",
        "unsigned",
        "bad signature",
        "truncated",
    ] {
        assert!(t.refused.get(why).copied().unwrap_or(0) > 0, "{why}");
    }
}

#[test]
fn a_slot_changed_after_its_commit_does_not_boot_and_the_older_one_is_not_booted_instead() {
    let layout = layout();
    let mut flash = device(&layout, 2);
    // Version 2 runs from slot 1; slot 0 still holds version 1, intact and validly signed.
    flash.mem[layout.model[1].start + HEADER_LEN + 7] ^= 1;
    assert!(matches!(
        update::boot(&flash, &layout, &trust()),
        Err(BootError::Refused {
            slot: 1,
            part: Part::Model,
            ..
        })
    ));
    // A fresh install recovers the device.
    update::install(
        &mut flash,
        &layout,
        &trust(),
        &model_at(3, &OPERATOR),
        &avatar_at(3, &OPERATOR),
    )
    .unwrap();
    assert_eq!(booted_versions(&flash, &layout), Ok((3, 3)));
}

#[test]
fn a_torn_record_leaves_the_other_copy_in_charge_and_a_blank_device_has_none() {
    let layout = layout();
    assert_eq!(
        update::boot(&SimFlash::new(layout.len()), &layout, &trust()),
        Err(BootError::NoRecord)
    );
    let mut flash = device(&layout, 2);
    // Version 2's record is copy 1; tear it.
    flash.mem[layout.records[1] + 5] ^= 0x80;
    assert_eq!(booted_versions(&flash, &layout), Ok((1, 1)));
}

#[test]
fn an_update_too_large_for_its_slot_is_refused_before_anything_is_written() {
    let layout = Layout::new(SECTOR, SECTOR);
    let mut flash = SimFlash::new(layout.len());
    let r = update::install(
        &mut flash,
        &layout,
        &trust(),
        &model_at(1, &OPERATOR),
        &avatar_at(1, &OPERATOR),
    );
    assert!(matches!(
        r,
        Err(UpdateError::TooLarge {
            part: Part::Model,
            ..
        })
    ));
    assert_eq!(flash.touched, 0);
}

#[test]
fn an_unverified_build_installs_plain_files_and_boots_them() {
    let layout = layout();
    let mut flash = SimFlash::new(layout.len());
    let r = update::install(
        &mut flash,
        &layout,
        &Trust::Unverified,
        crate::MODEL,
        stgt_firmware::avatar::AVATAR,
    )
    .unwrap();
    assert_eq!((r.model_version, r.avatar_version), (0, 0));
    let b = update::boot(&flash, &layout, &Trust::Unverified).unwrap();
    assert_eq!(b.verified, [Verified::Unverified; 2]);
    // The same flash under a keyed build: refused, the plain files are unsigned.
    assert!(matches!(
        update::boot(&flash, &layout, &trust()),
        Err(BootError::Refused {
            error: Error::Unsigned,
            ..
        })
    ));
}
