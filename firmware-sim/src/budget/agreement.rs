//! The estimate against the Cortex-M7 images' QEMU instruction counts: the cost model is fitted to
//! those counts, so a count that leaves its [`AGREEMENT`] band fails the run instead of letting
//! the model and the code drift apart. The counts also carry the target's painted stack, which
//! [`on_target`] puts in place of the host build's.

use std::fmt::Write as _;

use super::report::ms;
use super::{Estimate, Measured};
use crate::profile::Profile;
use crate::qemu::Counts;

/// Where this build's QEMU instruction count must lie relative to the Cortex-M7 cost model's
/// cycles (count / estimate): within a factor of two either way, since the model is fitted to
/// these counts (docs/BUDGETS.md, "Estimate against QEMU"). A change that moves a count out of
/// the band must refit the model and say why.
pub const AGREEMENT: [(&str, f64, f64); 2] = [("decode", 0.5, 2.0), ("draw", 0.5, 2.0)];

/// Whether counts from the Cortex-M7 images apply on `p`.
fn on_m7(p: &Profile) -> bool {
    p.part.contains("Cortex-M7")
}

/// `m` with the stack painted on the Cortex-M7 under QEMU where `q` (the image with `m`'s model)
/// applies to `p`: the target's own frames, not the host build's (which inlines and copies
/// differently).
pub fn on_target(m: &Measured, p: &Profile, q: Option<&Counts>) -> Measured {
    let mut m = m.clone();
    if let Some(q) = q
        && on_m7(p)
    {
        let n = |v: u64| usize::try_from(v).ok();
        m.stack = [n(q.parse_stack), n(q.decode_stack), n(q.draw_stack)];
        m.stack_source = "the Cortex-M7 image under QEMU";
    }
    m
}

/// One QEMU count against the estimate: the ratio, whether it lies in `stage`'s [`AGREEMENT`]
/// band, and the band.
#[allow(clippy::cast_precision_loss)] // counts far below 2^52
fn ratio(stage: &str, count: u64, cycles: f64) -> (f64, bool, (f64, f64)) {
    let r = count as f64 / cycles.max(1.0);
    let band = AGREEMENT
        .iter()
        .find(|a| a.0 == stage)
        .map_or((0.0, f64::INFINITY), |a| (a.1, a.2));
    (r, (band.0..=band.1).contains(&r), band)
}

/// The three compared stages of `e` with `q`: name, band stage, count, estimated cycles.
fn stages(e: &Estimate<'_>, q: &Counts) -> [(&'static str, &'static str, u64, f64); 3] {
    let draw = q.draw.get(e.m.lod).copied().unwrap_or(0);
    [
        ("decoder start", "decode", q.start, e.cycles[0]),
        ("decoded frame (mean)", "decode", q.frame_mean, e.cycles[1]),
        ("drawn frame", "draw", draw, e.cycles[2]),
    ]
}

/// The QEMU counts beside the estimate on a Cortex-M7 profile (`q`: the image with `e`'s model);
/// `Err` with the lines if a ratio leaves its [`AGREEMENT`] band.
#[allow(clippy::cast_precision_loss)] // counts far below 2^52
pub fn beside_qemu(e: &Estimate<'_>, q: &Counts) -> Result<String, String> {
    let p = e.p;
    if !on_m7(p) {
        return Ok("  QEMU: the counts are for a Cortex-M7; none for this profile".to_string());
    }
    let mut out = format!(
        "  QEMU mps2-an500 Cortex-M7, -icount shift=0 ({} frames): instructions of this build vs \
         the estimate's cycles:",
        q.frames
    );
    let mut outside = false;
    for (what, stage, count, cycles) in stages(e, q) {
        let (r, ok, (lo, hi)) = ratio(stage, count, cycles);
        outside |= !ok;
        let _ = write!(
            out,
            "\n    {what}: {count} instructions, estimate {cycles:.0} cycles, ratio {r:.1} \
             ({} {lo}..{hi})",
            if ok { "within" } else { "OUTSIDE" }
        );
    }
    let hz = p.clock_hz as f64;
    let draw = q.draw.get(e.m.lod).copied().unwrap_or(0);
    let caption = q.caption.map_or_else(String::new, |c| {
        format!(" (and {} for the caption strip)", ms(c as f64 / hz))
    });
    let _ = write!(
        out,
        "\n    this build at 1 instruction per cycle on {}: decode {} per frame, draw {} per \
         frame{caption}; painted stack on the Cortex-M7: model parse {} bytes, decode {} bytes, \
         draw {} bytes",
        p.name,
        ms(q.frame_mean as f64 / hz),
        ms(draw as f64 / hz),
        q.parse_stack,
        q.decode_stack,
        q.draw_stack
    );
    if outside { Err(out) } else { Ok(out) }
}

/// The README's second table: each Cortex-M7 image's QEMU counts beside the Cortex-M7 estimate,
/// per model and level of detail (`measured`: the budget's measurements; those without an image
/// are left out); `Err` if a ratio leaves its [`AGREEMENT`] band.
#[allow(clippy::cast_precision_loss)] // counts far below 2^52
pub fn qemu_table(measured: &[Measured], counts: &[Counts]) -> Result<String, String> {
    let m7: Vec<&Profile> = crate::profile::PROFILES
        .iter()
        // A `-sdram` variant runs the same code at the same clock: no column of its own.
        .filter(|p| on_m7(p) && p.sdram.is_none())
        .collect();
    let mut out =
        String::from("| model | LOD | decoder start | decoded frame (mean) | drawn frame |");
    for p in &m7 {
        let _ = write!(out, " {} at 1 instruction/cycle: decode, draw |", p.name);
    }
    out.push_str("\n|---|---|---|---|---|");
    for _ in &m7 {
        out.push_str("---|");
    }
    let mut outside = Vec::new();
    let mut notes = Vec::new();
    for m in measured {
        let (Some(p), Some(q)) = (
            m7.first(),
            crate::qemu::for_model(counts, m.model.bytes.len()),
        ) else {
            continue;
        };
        let e = Estimate::new(m, p);
        let _ = write!(out, "\n| {} | {} |", m.model.kind, m.lod);
        for (what, stage, count, cycles) in stages(&e, q) {
            let (r, ok, (lo, hi)) = ratio(stage, count, cycles);
            if !ok {
                outside.push(format!(
                    "{} LOD {} {what}: {r:.1} outside {lo}..{hi}",
                    m.model.kind, m.lod
                ));
            }
            let _ = write!(out, " {count} / {cycles:.0} = {r:.1} |");
        }
        let draw = q.draw.get(m.lod).copied().unwrap_or(0);
        for p in &m7 {
            let hz = p.clock_hz as f64;
            let _ = write!(
                out,
                " {}, {} |",
                ms(q.frame_mean as f64 / hz),
                ms(draw as f64 / hz)
            );
        }
        if m.lod == 0 {
            let caption = q.caption.map_or_else(String::new, |c| {
                format!("; the caption strip adds {c} instructions a frame")
            });
            notes.push(format!(
                "{}: painted stack on the Cortex-M7: model parse {} bytes, decode {} bytes, draw {} \
                 bytes; {} frames{caption}",
                m.model.kind, q.parse_stack, q.decode_stack, q.draw_stack, q.frames
            ));
        }
    }
    let _ = write!(
        out,
        "\n\nEach cell: QEMU instructions / estimated cycles = ratio. {}.",
        notes.join("; ")
    );
    if outside.is_empty() {
        Ok(out)
    } else {
        Err(format!(
            "{out}\nthe QEMU count left the stated band: {}",
            outside.join("; ")
        ))
    }
}
