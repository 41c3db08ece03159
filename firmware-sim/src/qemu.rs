//! The instruction counts of the Cortex-M7 images (`m7/`, built by `m7/run.sh`: one per bundled
//! model) under QEMU, read from their last line. Optional by design: where no image is built or
//! `qemu-system-arm` is missing, [`run`] says so and the report goes on without them.

use std::path::PathBuf;
use std::process::Command;

/// What `stgt-m7` printed on its `stgt-m7 counts:` line: instructions, and the painted stack on the
/// Cortex-M7.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Counts {
    /// Length of the model file the image embeds (which bundled model it is).
    pub model_bytes: usize,
    /// Frames decoded.
    pub frames: u64,
    /// The decoder's start (encoder, cross-attention keys and values).
    pub start: u64,
    /// Per decoded frame, mean and worst.
    pub frame_mean: u64,
    /// See [`Counts::frame_mean`].
    pub frame_max: u64,
    /// One drawn frame per level of detail.
    pub draw: Vec<u64>,
    /// Painted stack of parsing the model, decoding and drawing on the Cortex-M7, bytes.
    pub parse_stack: u64,
    /// See [`Counts::parse_stack`].
    pub decode_stack: u64,
    /// See [`Counts::decode_stack`].
    pub draw_stack: u64,
    /// Captioning a frame (the strip drawn into each band); `None` from an image without it.
    pub caption: Option<u64>,
}

/// The target dir a build script of `firmware-sim/<dir>` uses: `$CARGO_TARGET_DIR`, else the
/// `target/` beside its manifest (as `m7/run.sh` and `freestanding/check.sh` do).
pub fn target_dir(dir: &str) -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR").map_or_else(
        || {
            PathBuf::from(env!("CARGO_MANIFEST_DIR"))
                .join(dir)
                .join("target")
        },
        PathBuf::from,
    )
}

/// The images `m7/run.sh` builds: the default model's, then the joint-token STGT's.
pub fn images() -> [PathBuf; 2] {
    let dir = target_dir("m7").join("thumbv7em-none-eabihf/release");
    [dir.join("stgt-m7"), dir.join("stgt-m7-joint")]
}

/// The counts of the image that embeds a model of `model_bytes`.
pub fn for_model(counts: &[Counts], model_bytes: usize) -> Option<&Counts> {
    counts.iter().find(|c| c.model_bytes == model_bytes)
}

/// Parses the `stgt-m7 counts:` line of `output`.
pub fn parse(output: &str) -> Option<Counts> {
    let line = output
        .lines()
        .find_map(|l| l.strip_prefix("stgt-m7 counts:"))?;
    let get = |key: &str| -> Option<u64> {
        line.split_whitespace()
            .find_map(|kv| kv.strip_prefix(key)?.strip_prefix('='))?
            .parse()
            .ok()
    };
    let draw: Vec<u64> = (0..).map_while(|lod| get(&format!("draw{lod}"))).collect();
    Some(Counts {
        model_bytes: usize::try_from(get("model_bytes")?).ok()?,
        frames: get("frames")?,
        start: get("start")?,
        frame_mean: get("frame_mean")?,
        frame_max: get("frame_max")?,
        draw,
        parse_stack: get("parse_stack")?,
        decode_stack: get("decode_stack")?,
        draw_stack: get("draw_stack")?,
        caption: get("caption"),
    })
}

/// Runs every built image under `qemu-system-arm -M mps2-an500 -icount shift=0`; `Err` says why
/// there are no counts (none built, QEMU missing, an image failed).
pub fn run() -> Result<Vec<Counts>, String> {
    let built: Vec<PathBuf> = images().into_iter().filter(|p| p.exists()).collect();
    if built.is_empty() {
        return Err(format!(
            "{} is not built (firmware-sim/m7/run.sh builds and runs it)",
            images()[0].display()
        ));
    }
    built.iter().map(|elf| run_one(elf)).collect()
}

fn run_one(elf: &std::path::Path) -> Result<Counts, String> {
    let out = Command::new("qemu-system-arm")
        .args(["-M", "mps2-an500", "-cpu", "cortex-m7", "-nographic"])
        .args(["-monitor", "none", "-serial", "none"])
        .args(["-semihosting-config", "enable=on,target=native"])
        .args(["-icount", "shift=0", "-kernel"])
        .arg(elf)
        .output()
        .map_err(|e| format!("cannot run qemu-system-arm: {e}"))?;
    // QEMU writes the semihosting console to stderr.
    let text = String::from_utf8_lossy(&out.stderr) + String::from_utf8_lossy(&out.stdout);
    if !out.status.success() {
        return Err(format!(
            "{} failed under QEMU ({}): {}",
            elf.display(),
            out.status,
            text.trim()
        ));
    }
    parse(&text).ok_or(format!(
        "no counts in the output of {}: {}",
        elf.display(),
        text.trim()
    ))
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_counts_line_parses_and_a_missing_key_is_none() {
        let out = "stgt-m7: other\nstgt-m7 counts: model_bytes=5 frames=60 start=7 frame_mean=20 frame_max=21 \
                   parse_stack=9 decode_stack=10340 draw_stack=12424 caption=31 draw0=5 draw1=4\n";
        let c = super::parse(out).unwrap();
        assert_eq!((c.frames, c.frame_max, &c.draw[..]), (60, 21, &[5, 4][..]));
        assert_eq!(c.caption, Some(31));
        assert_eq!(super::for_model(&[c], 5).map(|c| c.start), Some(7));
        assert_eq!(super::parse("stgt-m7 counts: frames=60"), None);
    }
}
