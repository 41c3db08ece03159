//! The estimate for programs: `firmware-sim --profile NAME --json`, one object on one line. The
//! structs below are its schema, borrowed from the [`Estimate`]: serde writes their fields in
//! declaration order, so the order here is the key order scripts (and docs/BUDGETS.md) see.

use serde::Serialize;

use super::estimate::{self, Estimate};
use crate::qemu::Counts;

/// The whole object.
#[derive(Serialize)]
struct Report<'a> {
    profile: &'a str,
    model: &'a str,
    kind: &'a str,
    lod: usize,
    word: &'a str,
    flash: Flash,
    ram: Ram,
    /// `null` for a profile without external SDRAM.
    sdram: Option<Sdram>,
    stack: Stack,
    heap_allocations: usize,
    fps: f64,
    frames: usize,
    macs: Macs,
    vertices: usize,
    triangles: usize,
    pixels: usize,
    seconds: Seconds,
    playback: Playback,
    fits: bool,
    overflows: Vec<Overflow<'a>>,
    /// `null` without `--qemu` or without an image of this model.
    qemu: Option<Qemu<'a>>,
}

/// Bytes; `code` is `null` where no firmware image was built, `available` where the profile
/// keeps its files on a file system.
#[derive(Serialize)]
struct Flash {
    total: usize,
    code: Option<usize>,
    model: usize,
    avatar: usize,
    caption_font: usize,
    available: Option<usize>,
}

/// Bytes, by [`estimate::RamParts`] part.
#[derive(Serialize)]
struct Ram {
    total: usize,
    decoder: usize,
    decoder_static: bool,
    view: usize,
    avatar: usize,
    framebuffer: usize,
    ik: usize,
    stack: usize,
    decoded_frames: usize,
    available: usize,
}

/// External SDRAM, bytes: the two display framebuffers, and what the board has.
#[derive(Serialize)]
struct Sdram {
    total: usize,
    available: usize,
}

/// Painted peak stack, bytes; `null` where it reached past the painted range.
#[derive(Serialize)]
struct Stack {
    parse: Option<usize>,
    decode: Option<usize>,
    draw: Option<usize>,
}

/// int8 MACs of the decoder's start and per decoded frame.
#[derive(Serialize)]
struct Macs {
    start: u64,
    frame_mean: u64,
    frame_max: u64,
}

/// Estimated seconds.
#[derive(Serialize)]
struct Seconds {
    start: f64,
    decode_frame: f64,
    decode_frame_max: f64,
    draw_frame: f64,
    word: f64,
}

/// [`estimate::Playback`] as a kind and its one number of seconds: the first frame on screen
/// (`real-time`), playback's start (`decode-ahead`) or one drawn frame (`too-slow`).
#[derive(Serialize)]
struct Playback {
    kind: &'static str,
    seconds: f64,
}

/// One [`estimate::Overflow`].
#[derive(Serialize)]
struct Overflow<'a> {
    what: &'a str,
    needed: usize,
    available: usize,
    parts: &'a str,
}

/// The image's [`Counts`], less the model length that picked it.
#[derive(Serialize)]
struct Qemu<'a> {
    frames: u64,
    start: u64,
    frame_mean: u64,
    frame_max: u64,
    draw: &'a [u64],
    parse_stack: u64,
    decode_stack: u64,
    draw_stack: u64,
    /// Captioning a frame, instructions (`null` from an image without it).
    caption: Option<u64>,
}

impl Estimate<'_> {
    /// The report as one JSON object, with the QEMU counts if there are any.
    pub fn json(&self, qemu: Option<&Counts>) -> String {
        let (m, p, r) = (self.m, self.p, &self.ram_parts);
        let (kind, seconds) = match self.playback {
            estimate::Playback::RealTime { first_frame } => ("real-time", first_frame),
            estimate::Playback::DecodeAhead { latency } => ("decode-ahead", latency),
            estimate::Playback::TooSlow { fps } => ("too-slow", 1.0 / fps),
        };
        let report = Report {
            profile: p.name,
            model: m.model.path,
            kind: m.model.kind,
            lod: m.lod,
            word: &m.word,
            flash: Flash {
                total: self.flash,
                code: m.code.as_ref().map(|c| c.bytes),
                model: m.model.bytes.len(),
                avatar: m.avatar_flash,
                caption_font: m.font_flash,
                available: p.flash,
            },
            ram: Ram {
                total: self.ram,
                decoder: r.decoder,
                decoder_static: m.static_decoder,
                view: r.view,
                avatar: r.avatar,
                framebuffer: r.framebuffer,
                ik: r.ik,
                stack: r.stack,
                decoded_frames: r.decoded_frames,
                available: p.ram,
            },
            sdram: p.sdram.map(|have| Sdram {
                total: self.sdram,
                available: have,
            }),
            stack: Stack {
                parse: m.stack[0],
                decode: m.stack[1],
                draw: m.stack[2],
            },
            heap_allocations: m.heap_calls,
            fps: m.fps,
            frames: m.frames,
            macs: Macs {
                start: m.macs.start,
                frame_mean: m.macs.mean(),
                frame_max: m.macs.max(),
            },
            vertices: m.vertices,
            triangles: m.triangles,
            pixels: m.stats.pixels,
            seconds: Seconds {
                start: self.start,
                decode_frame: self.decode_mean,
                decode_frame_max: self.decode_max,
                draw_frame: self.draw,
                word: self.word,
            },
            playback: Playback { kind, seconds },
            fits: self.overflows.is_empty(),
            overflows: self
                .overflows
                .iter()
                .map(|o| Overflow {
                    what: o.what,
                    needed: o.needed,
                    available: o.available,
                    parts: &o.parts,
                })
                .collect(),
            qemu: qemu.map(|q| Qemu {
                frames: q.frames,
                start: q.start,
                frame_mean: q.frame_mean,
                frame_max: q.frame_max,
                draw: &q.draw,
                parse_stack: q.parse_stack,
                decode_stack: q.decode_stack,
                draw_stack: q.draw_stack,
                caption: q.caption,
            }),
        };
        // serde_json fails only on a map with keys that are not strings, or on a failing writer;
        // there is neither here (a float that is not finite is written as `null`).
        serde_json::to_string(&report).expect("the report serializes")
    }
}
