//! The estimate for people: the report of `firmware-sim --profile NAME` and the README's budget
//! table, one row per profile, model and level of detail. Only formatting: every number and
//! verdict comes from [`Estimate`].

use stgt_firmware::avatar::{BAND_ROWS, HEIGHT};

use super::{Estimate, HOST_STACK, Playback};

/// Seconds as milliseconds, to a tenth.
pub(super) fn ms(s: f64) -> String {
    format!("{:.1} ms", s * 1e3)
}

fn stack_text(s: Option<usize>) -> String {
    s.map_or("more than the painted range".to_string(), |n| {
        format!("{n} bytes")
    })
}

impl std::fmt::Display for Playback {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Playback::RealTime { first_frame } => {
                write!(f, "real time, first frame after {}", ms(first_frame))
            }
            Playback::DecodeAhead { latency } => write!(
                f,
                "not real time: decode ahead, playback starts after {}",
                ms(latency)
            ),
            Playback::TooSlow { fps } => {
                write!(f, "not real time: drawing alone reaches {fps:.1} fps")
            }
        }
    }
}

impl std::fmt::Display for Estimate<'_> {
    /// The report of `firmware-sim --profile NAME`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (m, p) = (self.m, self.p);
        writeln!(f, "profile {}: {}", p.name, p.part)?;
        writeln!(f, "  cost model: {}", p.cost.source)?;
        writeln!(
            f,
            "  model {} ({}), avatar LOD {} of {}, word {}",
            m.model.path, m.model.kind, m.lod, m.lods, m.word
        )?;
        let code = m.code.as_ref().map_or_else(
            || "code not measured (no firmware image built)".to_string(),
            |c| format!("code {} (from {})", c.bytes, c.image),
        );
        writeln!(
            f,
            "  flash: {} bytes = {code} + model {} + avatar LOD {} {} + caption font {}{}",
            self.flash,
            m.model.bytes.len(),
            m.lod,
            m.avatar_flash,
            m.font_flash,
            p.flash
                .map_or(" (storage: file system)".to_string(), |h| format!(
                    " of {h}"
                ))
        )?;
        writeln!(
            f,
            "  RAM: {} bytes of {} = {} (decoder plan: {} f32 words + {} i8 bytes, {}; band buffer \
             320x{} RGB565 + z, the 320x240 image drawn in {} bands)",
            self.ram,
            p.ram,
            self.ram_parts,
            m.plan.f32_words,
            m.plan.i8_bytes,
            if m.static_decoder {
                "in static storage"
            } else {
                "reserved at start-up"
            },
            BAND_ROWS,
            HEIGHT.div_ceil(BAND_ROWS),
        )?;
        if let Some(have) = p.sdram {
            writeln!(
                f,
                "  SDRAM: {} bytes of {have} (two 320x240 RGB565 display framebuffers the LCD \
                 controller scans out; each band is copied there when drawn)",
                self.sdram
            )?;
        }
        writeln!(
            f,
            "  peak stack (painted in {}): model parse {}, decode {}, draw {}{}",
            m.stack_source,
            stack_text(m.stack[0]),
            stack_text(m.stack[1]),
            stack_text(m.stack[2]),
            if m.stack_source == HOST_STACK && p.part.contains("Cortex-M7") {
                " (the host build's frames are larger; --qemu paints the Cortex-M7 image's)"
            } else {
                ""
            }
        )?;
        writeln!(f, "  heap allocations after start-up: {}", m.heap_calls)?;
        writeln!(
            f,
            "  decode: {} frames ({}); int8 MACs: start {}, per frame mean {} max {}",
            m.frames,
            if m.ended {
                "ended by the counter"
            } else {
                "stopped at the frame limit"
            },
            m.macs.start,
            m.macs.mean(),
            m.macs.max()
        )?;
        writeln!(
            f,
            "  draw: {} vertices skinned, {} triangles ({} drawn, {} culled), {} pixels written",
            m.vertices, m.triangles, m.stats.drawn, m.stats.culled, m.stats.pixels
        )?;
        writeln!(
            f,
            "  estimated: start {}, decode {} per frame (worst {}), draw {} per frame, word {}",
            ms(self.start),
            ms(self.decode_mean),
            ms(self.decode_max),
            ms(self.draw),
            ms(self.word)
        )?;
        match self.overflow_line() {
            // The verdict first: a timing of a configuration that cannot run is only a what-if.
            Some(line) => write!(
                f,
                "  DOES NOT FIT: {line}\n  playback at {} fps, if it fitted: {}",
                m.fps, self.playback
            )?,
            None => write!(f, "  playback at {} fps: {}", m.fps, self.playback)?,
        }
        Ok(())
    }
}

fn kib(n: usize) -> String {
    #[allow(clippy::cast_precision_loss)]
    let k = n as f64 / 1024.0;
    format!("{k:.0} KiB")
}

/// The header of [`markdown_row`]'s table.
pub const MARKDOWN_HEADER: &str = "| profile | model | LOD (triangles) | flash | RAM | \
    MACs/frame (mean) | pixels | decode/frame | draw/frame | word | playback |\n\
    |---|---|---|---|---|---|---|---|---|---|---|";

/// One row of the README's budget table.
pub fn markdown_row(e: &Estimate<'_>) -> String {
    let (m, p) = (e.m, e.p);
    let fits = |what: &str, have: Option<usize>, need: usize| {
        let over = e.overflows.iter().any(|o| o.what == what);
        match have {
            Some(h) if over => format!("**{} > {}**", kib(need), kib(h)),
            Some(h) => format!("{} of {}", kib(need), kib(h)),
            None => kib(need),
        }
    };
    let playback = match e.playback {
        _ if !e.overflows.is_empty() => "does not fit".to_string(),
        Playback::RealTime { first_frame } => {
            format!("real time (first frame {})", ms(first_frame))
        }
        Playback::DecodeAhead { latency } => format!("decode ahead, starts after {}", ms(latency)),
        Playback::TooSlow { fps } => format!("too slow ({fps:.1} fps)"),
    };
    let ram = match p.sdram {
        Some(have) => format!(
            "{} + SDRAM {}",
            fits("RAM", Some(p.ram), e.ram),
            fits("SDRAM", Some(have), e.sdram)
        ),
        None => fits("RAM", Some(p.ram), e.ram),
    };
    format!(
        "| {} | {} | {} ({}) | {} | {} | {} | {} | {} | {} | {} | {} |",
        p.name,
        m.model.kind,
        m.lod,
        m.triangles,
        fits("flash", p.flash, e.flash),
        ram,
        m.macs.mean(),
        m.stats.pixels,
        ms(e.decode_mean),
        ms(e.draw),
        ms(e.word),
        playback
    )
}
