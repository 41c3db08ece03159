//! Over-the-air updates into A/B slots, and the boot that picks what to run (MCUboot's swap-free
//! "direct XIP" scheme: the device runs from whichever slot the switch record names).
//!
//! Flash holds two copies of a small switch record, then two slots, each with a model region and
//! an avatar region. An update is written to the slot that is *not* running, read back and verified
//! ([`stgt_weights::signed::verify`]: signature, key, no older content version than the running
//! one), and only then committed by writing a new record (sequence + 1) over the older of the two
//! copies. The running slot and the newest record are never written during an update, so a power
//! cut at any byte leaves the device booting what it ran before; a cut inside the record write
//! leaves that copy torn (its CRC fails) and the other copy in charge.
//!
//! The boot reads both records, takes the valid one with the higher sequence and verifies its slot
//! with the build's [`Trust`], at least at the versions the record names. It never falls back to
//! the other slot: that slot holds an older version (or a half-written update), and booting it would
//! be a rollback.
//!
//! [`install`] and [`boot`] allocate nothing: flash is reached through [`Flash`], files are borrowed
//! slices of it. [`SimFlash`] is the simulator's flash, with the power cuts and bit flips of the tests.

use core::fmt;
use core::ops::Range;

use stgt_weights::envelope::{self, Format};
use stgt_weights::signed::{self, Trust, Verified};

/// Erase granularity of the simulated NOR flash (4 KiB sectors, as on the STM32H7's and the
/// RT1170's external QSPI parts).
pub const SECTOR: usize = 4096;

/// The power failed mid-operation: everything up to the cut was written, nothing after.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PowerCut;

/// NOR flash as the update sees it: memory-mapped reads, sector erases, byte programming.
pub trait Flash {
    /// The whole device, as mapped into the address space.
    fn bytes(&self) -> &[u8];
    /// Sets the `SECTOR` bytes starting at `at` (a multiple of `SECTOR`) to `0xFF`.
    fn erase(&mut self, at: usize) -> Result<(), PowerCut>;
    /// Writes `data` at `at` (into erased bytes).
    fn program(&mut self, at: usize, data: &[u8]) -> Result<(), PowerCut>;
}

/// Where the records and slots lie.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Layout {
    /// Start of each record copy (one sector each).
    pub records: [usize; 2],
    /// Model region of each slot.
    pub model: [Range<usize>; 2],
    /// Avatar region of each slot.
    pub avatar: [Range<usize>; 2],
}

fn sectors(bytes: usize) -> usize {
    bytes.div_ceil(SECTOR) * SECTOR
}

impl Layout {
    /// Two record sectors, then slot 0 and slot 1, each a model region of at least
    /// `model_capacity` bytes followed by an avatar region of at least `avatar_capacity`.
    pub fn new(model_capacity: usize, avatar_capacity: usize) -> Layout {
        let (m, a) = (sectors(model_capacity), sectors(avatar_capacity));
        let slot = |i: usize| 2 * SECTOR + i * (m + a);
        Layout {
            records: [0, SECTOR],
            model: [slot(0)..slot(0) + m, slot(1)..slot(1) + m],
            avatar: [slot(0) + m..slot(1), slot(1) + m..slot(2)],
        }
    }

    /// Bytes of flash the layout spans.
    pub fn len(&self) -> usize {
        self.avatar[1].end
    }
}

const RECORD_MAGIC: [u8; 4] = *b"STGR";
/// magic 4, sequence 4, slot 1, model length 4, avatar length 4, model version 4, avatar
/// version 4, CRC32 of the bytes before it 4.
pub const RECORD_LEN: usize = 29;

/// The switch record: which slot runs, how long its files are, and the versions they were
/// verified at (the floor below which nothing may load again).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Record {
    /// Incremented by every committed update; the valid copy with the higher one is in charge.
    pub sequence: u32,
    /// Slot 0 or 1.
    pub slot: u8,
    /// Length of the model file in the slot's model region.
    pub model_len: u32,
    /// Length of the avatar file in the slot's avatar region.
    pub avatar_len: u32,
    /// Content version of the model (0 for a build that runs unverified).
    pub model_version: u32,
    /// Content version of the avatar.
    pub avatar_version: u32,
}

impl Record {
    fn to_bytes(self) -> [u8; RECORD_LEN] {
        let mut b = [0u8; RECORD_LEN];
        b[0..4].copy_from_slice(&RECORD_MAGIC);
        b[4..8].copy_from_slice(&self.sequence.to_le_bytes());
        b[8] = self.slot;
        b[9..13].copy_from_slice(&self.model_len.to_le_bytes());
        b[13..17].copy_from_slice(&self.avatar_len.to_le_bytes());
        b[17..21].copy_from_slice(&self.model_version.to_le_bytes());
        b[21..25].copy_from_slice(&self.avatar_version.to_le_bytes());
        let crc = envelope::crc32(&b[..RECORD_LEN - 4]);
        b[RECORD_LEN - 4..].copy_from_slice(&crc.to_le_bytes());
        b
    }

    /// The record at the start of `bytes`, if it is whole: magic, CRC and slot number hold.
    fn read(bytes: &[u8]) -> Option<Record> {
        let b: &[u8; RECORD_LEN] = bytes.get(..RECORD_LEN)?.try_into().ok()?;
        let u32_at = |at: usize| u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]]);
        if b[0..4] != RECORD_MAGIC
            || u32_at(RECORD_LEN - 4) != envelope::crc32(&b[..RECORD_LEN - 4])
        {
            return None;
        }
        (b[8] < 2).then(|| Record {
            sequence: u32_at(4),
            slot: b[8],
            model_len: u32_at(9),
            avatar_len: u32_at(13),
            model_version: u32_at(17),
            avatar_version: u32_at(21),
        })
    }
}

/// The two record copies as found: each `None` where torn, erased or never written.
fn records(flash: &impl Flash, layout: &Layout) -> [Option<Record>; 2] {
    layout
        .records
        .map(|at| flash.bytes().get(at..).and_then(Record::read))
}

/// Which copy is in charge: the valid one with the higher sequence.
fn newest(found: [Option<Record>; 2]) -> Option<(usize, Record)> {
    match found {
        [Some(a), Some(b)] if b.sequence > a.sequence => Some((1, b)),
        [Some(a), _] => Some((0, a)),
        [None, Some(b)] => Some((1, b)),
        [None, None] => None,
    }
}

/// Which file of a pair.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    /// The model file.
    Model,
    /// The avatar file.
    Avatar,
}

impl fmt::Display for Part {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Part::Model => "model",
            Part::Avatar => "avatar",
        })
    }
}

/// Why an update was not committed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UpdateError {
    /// The file does not fit its region.
    TooLarge {
        /// Which file.
        part: Part,
        /// Its length.
        len: usize,
        /// The region's.
        capacity: usize,
    },
    /// The file, as read back from flash, may not load ([`signed::verify`]'s reason).
    Refused {
        /// Which file.
        part: Part,
        /// Why.
        error: stgt_weights::Error,
    },
    /// The power failed before the switch was committed.
    PowerCut,
}

impl From<PowerCut> for UpdateError {
    fn from(_: PowerCut) -> Self {
        UpdateError::PowerCut
    }
}

impl fmt::Display for UpdateError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            UpdateError::TooLarge {
                part,
                len,
                capacity,
            } => write!(
                f,
                "{part} file of {len} bytes does not fit its {capacity}-byte slot region"
            ),
            UpdateError::Refused { part, error } => write!(f, "{part} file {error}"),
            UpdateError::PowerCut => f.write_str("power cut before the slot switch was committed"),
        }
    }
}

/// Why the device has nothing to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BootError {
    /// Neither record copy is valid: the device was never provisioned.
    NoRecord,
    /// The slot the record names does not verify (its flash changed after it was committed).
    Refused {
        /// The slot.
        slot: u8,
        /// Which file.
        part: Part,
        /// Why.
        error: stgt_weights::Error,
    },
}

impl fmt::Display for BootError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BootError::NoRecord => f.write_str("no valid switch record: nothing was installed"),
            BootError::Refused { slot, part, error } => {
                write!(f, "slot {slot}: {part} file {error}")
            }
        }
    }
}

/// What booted.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Booted {
    /// The record in charge.
    pub record: Record,
    /// The model file's bytes in flash.
    pub model: Range<usize>,
    /// The avatar file's bytes in flash.
    pub avatar: Range<usize>,
    /// What verification established about each.
    pub verified: [Verified; 2],
}

fn file_range(region: &Range<usize>, len: u32) -> Range<usize> {
    let len = usize::try_from(len).unwrap_or(usize::MAX);
    region.start..region.start.saturating_add(len.min(region.len()))
}

fn check(
    flash: &impl Flash,
    range: &Range<usize>,
    format: &Format,
    trust: &Trust,
) -> Result<Verified, stgt_weights::Error> {
    let bytes = flash.bytes().get(range.clone()).unwrap_or(&[]);
    signed::verify(bytes, format, trust)
}

/// Verifies the model and the avatar file at `files` under `trust`, each at least at its floor;
/// the first refusal names its file.
fn check_pair(
    flash: &impl Flash,
    files: [&Range<usize>; 2],
    trust: &Trust,
    floors: [u32; 2],
) -> Result<[Verified; 2], (Part, stgt_weights::Error)> {
    let formats = [
        (Part::Model, &stgt_weights::model::FORMAT),
        (Part::Avatar, &stgt_weights::avatar::FORMAT),
    ];
    let mut verified = [Verified::Unverified; 2];
    for (((v, (part, format)), range), floor) in
        verified.iter_mut().zip(formats).zip(files).zip(floors)
    {
        *v = check(flash, range, format, &trust.at_least(floor)).map_err(|e| (part, e))?;
    }
    Ok(verified)
}

/// The content version a verification established (0 where the build runs unverified).
fn version(v: Verified) -> u32 {
    match v {
        Verified::Signed {
            content_version, ..
        } => content_version,
        Verified::Unverified => 0,
    }
}

/// Picks the record in charge and verifies its slot (see the module doc).
pub fn boot(flash: &impl Flash, layout: &Layout, trust: &Trust) -> Result<Booted, BootError> {
    let (_, record) = newest(records(flash, layout)).ok_or(BootError::NoRecord)?;
    let slot = usize::from(record.slot);
    let model = file_range(&layout.model[slot], record.model_len);
    let avatar = file_range(&layout.avatar[slot], record.avatar_len);
    let verified = check_pair(
        flash,
        [&model, &avatar],
        trust,
        [record.model_version, record.avatar_version],
    )
    .map_err(|(part, error)| BootError::Refused {
        slot: record.slot,
        part,
        error,
    })?;
    Ok(Booted {
        record,
        model,
        avatar,
        verified,
    })
}

fn write_region(
    flash: &mut impl Flash,
    region: &Range<usize>,
    file: &[u8],
) -> Result<(), PowerCut> {
    for at in region
        .clone()
        .step_by(SECTOR)
        .take(file.len().div_ceil(SECTOR))
    {
        flash.erase(at)?;
    }
    flash.program(region.start, file)
}

/// Writes `model` and `avatar` into the slot not running, verifies them there and commits the
/// switch. Returns the committed record; on any error the device still boots what it ran before.
pub fn install(
    flash: &mut impl Flash,
    layout: &Layout,
    trust: &Trust,
    model: &[u8],
    avatar: &[u8],
) -> Result<Record, UpdateError> {
    let current = newest(records(flash, layout));
    let (copy, slot, floor, sequence) = match current {
        Some((copy, r)) => (
            1 - copy,
            1 - usize::from(r.slot),
            (r.model_version, r.avatar_version),
            r.sequence.wrapping_add(1),
        ),
        // First provisioning: slot 0, record copy 0.
        None => (0, 0, (0, 0), 1),
    };
    for (part, file, region) in [
        (Part::Model, model, &layout.model[slot]),
        (Part::Avatar, avatar, &layout.avatar[slot]),
    ] {
        if file.len() > region.len() {
            return Err(UpdateError::TooLarge {
                part,
                len: file.len(),
                capacity: region.len(),
            });
        }
    }
    write_region(flash, &layout.model[slot], model)?;
    write_region(flash, &layout.avatar[slot], avatar)?;

    // Verify what flash now holds, not what was meant to be written.
    let model_range = layout.model[slot].start..layout.model[slot].start + model.len();
    let avatar_range = layout.avatar[slot].start..layout.avatar[slot].start + avatar.len();
    let [m, a] = check_pair(
        flash,
        [&model_range, &avatar_range],
        trust,
        [floor.0, floor.1],
    )
    .map_err(|(part, error)| UpdateError::Refused { part, error })?;

    let len = |n: usize| u32::try_from(n).unwrap_or(u32::MAX);
    let record = Record {
        sequence,
        slot: slot as u8,
        model_len: len(model.len()),
        avatar_len: len(avatar.len()),
        model_version: version(m),
        avatar_version: version(a),
    };
    let at = layout.records[copy];
    flash.erase(at)?;
    flash.program(at, &record.to_bytes())?;
    Ok(record)
}

/// Flash in memory with a power cut after a set number of bytes touched (erased or programmed),
/// and bits flipped as they are programmed: the fault injector of the update path.
#[derive(Debug, Clone)]
pub struct SimFlash {
    /// The device's contents.
    pub mem: Vec<u8>,
    /// Bytes that may still be touched before the power fails; `None`: it never does.
    pub budget: Option<usize>,
    /// Absolute bit positions (byte · 8 + bit) stored inverted when programmed.
    pub flips: Vec<usize>,
    /// Bytes touched so far.
    pub touched: usize,
}

impl SimFlash {
    /// Erased flash of `len` bytes with no faults.
    pub fn new(len: usize) -> SimFlash {
        SimFlash {
            mem: vec![0xFF; len],
            budget: None,
            flips: Vec::new(),
            touched: 0,
        }
    }

    /// How many of `n` bytes may be touched before the cut; takes them from the budget.
    fn take(&mut self, n: usize) -> usize {
        let allowed = self.budget.map_or(n, |b| b.min(n));
        if let Some(b) = self.budget.as_mut() {
            *b -= allowed;
        }
        self.touched += allowed;
        allowed
    }
}

impl Flash for SimFlash {
    fn bytes(&self) -> &[u8] {
        &self.mem
    }

    fn erase(&mut self, at: usize) -> Result<(), PowerCut> {
        let end = (at + SECTOR).min(self.mem.len());
        let n = self.take(end.saturating_sub(at));
        self.mem[at..at + n].fill(0xFF);
        if n < end - at { Err(PowerCut) } else { Ok(()) }
    }

    fn program(&mut self, at: usize, data: &[u8]) -> Result<(), PowerCut> {
        let n = self.take(data.len());
        for (i, &d) in data[..n].iter().enumerate() {
            // NOR programming only clears bits.
            self.mem[at + i] &= d;
        }
        for &bit in &self.flips {
            if (at * 8..(at + n) * 8).contains(&bit) {
                self.mem[bit / 8] ^= 1 << (bit % 8);
            }
        }
        if n < data.len() {
            Err(PowerCut)
        } else {
            Ok(())
        }
    }
}
