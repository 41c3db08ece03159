//! What the measured counts cost on one profile: time from its cost model, how the word plays,
//! and the flash and RAM it needs against what the profile has. Kept apart from [`super::measure`]
//! because one measurement is estimated on every profile, and from the reports, which only print
//! what is decided here.

use std::fmt::Write as _;

use stgt_core::ik::IkState;
use stgt_firmware::avatar::{HEIGHT, WIDTH};
use stgt_weights::ModelView;

use super::Measured;
use crate::profile::Profile;

/// One decoded frame kept for playback (50 joints × 3 f32), when the word is decoded ahead.
const FRAME_BYTES: usize = stgt_core::graph::JOINTS * 3 * 4;

/// The display framebuffers a board with SDRAM keeps there: two 320×240 RGB565 frames, one
/// scanned out by the LCD controller while the bands of the next are copied into the other.
pub const DISPLAY_FRAMEBUFFERS: usize = 2 * WIDTH * HEIGHT * 2;

/// Avatar working memory per vertex of a level (`FramePlan::mesh_bytes` of one vertex), for
/// saying how many vertices the rest of a part's RAM leaves room for.
fn bytes_per_vertex() -> usize {
    stgt_core::avatar::FramePlan {
        vertices: 1,
        chunks: 0,
        derived_normals: 0,
        width: WIDTH,
        height: HEIGHT,
    }
    .mesh_bytes()
}

/// How the word plays on the profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Playback {
    /// Each frame is decoded and drawn within its period; playback starts after the first.
    RealTime {
        /// Seconds from the request to the first frame on screen.
        first_frame: f64,
    },
    /// Frames take longer than their period to decode: decoding runs ahead, playback waits.
    DecodeAhead {
        /// Seconds from the request until playback can start and never stall.
        latency: f64,
    },
    /// Drawing alone takes longer than a frame period.
    TooSlow {
        /// Frames per second the renderer reaches.
        fps: f64,
    },
}

/// Something the profile cannot hold.
#[derive(Debug, Clone, PartialEq)]
pub struct Overflow {
    /// `flash`, `RAM` or `SDRAM`.
    pub what: &'static str,
    /// Bytes needed and what they are.
    pub needed: usize,
    /// See [`Overflow::needed`].
    pub parts: String,
    /// Bytes the profile has.
    pub available: usize,
}

/// The measured counts on one profile.
#[derive(Debug, Clone)]
pub struct Estimate<'a> {
    /// The measurement.
    pub m: &'a Measured,
    /// The profile.
    pub p: &'a Profile,
    /// Estimated cycles: decoder start, mean decoded frame, one drawn frame.
    pub cycles: [f64; 3],
    /// Seconds: encoder start, mean and worst decoded frame, one drawn frame, the whole word.
    pub start: f64,
    /// See [`Estimate::start`].
    pub decode_mean: f64,
    /// See [`Estimate::start`].
    pub decode_max: f64,
    /// See [`Estimate::start`].
    pub draw: f64,
    /// See [`Estimate::start`].
    pub word: f64,
    /// How the word plays.
    pub playback: Playback,
    /// Flash needed (code, model, avatar at this level).
    pub flash: usize,
    /// RAM needed: the sum of [`Estimate::ram_parts`].
    pub ram: usize,
    /// External SDRAM needed ([`DISPLAY_FRAMEBUFFERS`]) where the profile has it, else 0.
    pub sdram: usize,
    /// What the RAM holds, each part once: the report, its JSON and the overflow line all list
    /// these, so their sums agree.
    pub ram_parts: RamParts,
    /// What does not fit.
    pub overflows: Vec<Overflow>,
}

/// The RAM a configuration needs, by part (bytes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RamParts {
    /// The decoder's plan (f32 words and int8 bytes).
    pub decoder: usize,
    /// The parsed model view.
    pub view: usize,
    /// The avatar's per-frame buffers.
    pub avatar: usize,
    /// One band of colour and depth (the frame is drawn band by band).
    pub framebuffer: usize,
    /// The IK state carried between frames.
    pub ik: usize,
    /// The painted peak stack.
    pub stack: usize,
    /// Frames decoded ahead of playback (0 when it plays in real time).
    pub decoded_frames: usize,
}

impl RamParts {
    /// Their sum.
    pub fn total(&self) -> usize {
        self.decoder
            + self.view
            + self.avatar
            + self.framebuffer
            + self.ik
            + self.stack
            + self.decoded_frames
    }
}

impl std::fmt::Display for RamParts {
    /// `decoder plan D + model view V + …`, each part named once.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "decoder plan {} + model view {} + avatar buffers {} + band buffer {} + IK state {} + \
             stack {}",
            self.decoder, self.view, self.avatar, self.framebuffer, self.ik, self.stack
        )?;
        if self.decoded_frames > 0 {
            write!(f, " + decoded frames {}", self.decoded_frames)?;
        }
        Ok(())
    }
}

impl<'a> Estimate<'a> {
    /// Applies `p`'s cost model to `m` and checks its memory.
    #[allow(clippy::cast_precision_loss)] // counts far below 2^52
    pub fn new(m: &'a Measured, p: &'a Profile) -> Self {
        let c = &p.cost;
        let hz = p.clock_hz as f64;
        let mac_cycles = |macs: u64| macs as f64 / c.macs_per_cycle;
        let mac_s = |macs: u64| mac_cycles(macs) / hz;
        let draw_cycles = m.vertices as f64 * c.cycles_per_vertex
            + m.triangles as f64 * c.cycles_per_triangle
            + m.stats.pixels as f64 * c.cycles_per_pixel
            + (WIDTH * HEIGHT) as f64 * c.cycles_per_clear;
        let draw = draw_cycles / hz;
        let decode: Vec<f64> = m.macs.frames.iter().map(|&n| mac_s(n)).collect();
        // The decoder's start also zeroes its whole plan (the KV caches above all).
        let start_cycles =
            mac_cycles(m.macs.start) + m.decoder_ram() as f64 / c.fill_bytes_per_cycle;
        let start = start_cycles / hz;
        let period = 1.0 / m.fps;
        // The decoding core's spare time per period once playback runs: all of it where another
        // core draws, else what drawing leaves. Frame k (from 0) must be decoded by
        // `latency + k·period`; decoding alone before playback, then in the spare time.
        let spare = if p.cores >= 2 { period } else { period - draw };
        let mut done = start;
        let mut latency = 0.0f64;
        for (k, d) in decode.iter().enumerate() {
            done += d;
            latency = latency.max(done - k as f64 * spare);
        }
        let first_frame = start + decode.first().copied().unwrap_or(0.0) + draw;
        let decode_max = decode.iter().copied().fold(0.0, f64::max);
        let playback = if draw > period {
            Playback::TooSlow { fps: 1.0 / draw }
        } else if decode_max <= spare {
            Playback::RealTime { first_frame }
        } else {
            Playback::DecodeAhead {
                latency: latency + draw,
            }
        };
        let code = m.code.as_ref().map_or(0, |c| c.bytes);
        let flash = code + m.model.bytes.len() + m.avatar_flash + m.font_flash;
        let ahead = match playback {
            Playback::DecodeAhead { .. } => m.frames * FRAME_BYTES,
            _ => 0,
        };
        let ram_parts = RamParts {
            decoder: m.decoder_ram(),
            view: size_of::<ModelView<'static>>(),
            avatar: m.avatar_ram,
            framebuffer: m.framebuffer,
            ik: size_of::<IkState>(),
            stack: m.stack_peak().unwrap_or(0),
            decoded_frames: ahead,
        };
        let ram = ram_parts.total();
        let mut overflows = Vec::new();
        if ram > p.ram {
            overflows.push(Overflow {
                what: "RAM",
                needed: ram,
                parts: ram_parts.to_string(),
                available: p.ram,
            });
            // What the rest leaves for the avatar: the vertex count a smaller mesh must keep to.
            let rest = ram - m.avatar_ram;
            let room = p.ram.saturating_sub(rest) / bytes_per_vertex();
            if let Some(o) = overflows.last_mut() {
                let _ = write!(
                    o.parts,
                    "; the rest leaves room for an avatar of {room} vertices (this level skins {})",
                    m.vertices
                );
            }
        }
        let sdram = p.sdram.map_or(0, |_| DISPLAY_FRAMEBUFFERS);
        if let Some(have) = p.sdram
            && sdram > have
        {
            overflows.push(Overflow {
                what: "SDRAM",
                needed: sdram,
                parts: "two 320x240 RGB565 display framebuffers".to_string(),
                available: have,
            });
        }
        if let Some(have) = p.flash
            && flash > have
        {
            overflows.push(Overflow {
                what: "flash",
                needed: flash,
                parts: format!(
                    "code {code} + model {} + avatar LOD {} {}",
                    m.model.bytes.len(),
                    m.lod,
                    m.avatar_flash
                ),
                available: have,
            });
        }
        Estimate {
            m,
            p,
            cycles: [start_cycles, mac_cycles(m.macs.mean()), draw_cycles],
            start,
            decode_mean: mac_s(m.macs.mean()),
            decode_max,
            draw,
            word: start + decode.iter().sum::<f64>() + m.frames as f64 * draw,
            playback,
            flash,
            ram,
            sdram,
            ram_parts,
            overflows,
        }
    }

    /// The one line that says what overflows, if anything does.
    pub fn overflow_line(&self) -> Option<String> {
        if self.overflows.is_empty() {
            return None;
        }
        let what: Vec<String> = self
            .overflows
            .iter()
            .map(|o| {
                format!(
                    "{} needs {} bytes ({}) but {} has {}",
                    o.what, o.needed, o.parts, self.p.name, o.available
                )
            })
            .collect();
        Some(format!(
            "{} with avatar LOD {} does not fit {}: {}",
            self.m.model.path,
            self.m.lod,
            self.p.name,
            what.join("; ")
        ))
    }
}
