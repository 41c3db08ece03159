//! The commands beside the bare bring-up: the profile report, the budget table, and the A/B
//! update and boot of a simulated flash image.

use std::process::ExitCode;

use stgt_firmware::sign;

use crate::budget::{self, Estimate, MODELS, Measured, Model};
use crate::update::{self, Flash, Layout, SimFlash};
use crate::{profile, qemu, trust};

/// Options of `--profile`.
struct Report {
    profile: &'static profile::Profile,
    word: String,
    language: Option<String>,
    model: Model,
    lod: usize,
    json: bool,
    qemu: bool,
}

fn value<'a>(args: &mut impl Iterator<Item = &'a String>, flag: &str) -> Result<&'a str, String> {
    args.next()
        .map(String::as_str)
        .ok_or(format!("{flag} needs a value\n{}", crate::USAGE))
}

/// A bundled model by name (`default`, `stgt`) or path, else a file read once at start-up.
fn model(name: &str) -> Result<Model, String> {
    let bundled = MODELS.iter().find(|m| {
        m.path == name
            || m.path
                .strip_prefix("models/")
                .and_then(|p| p.strip_suffix(".stgt"))
                == Some(name)
    });
    if let Some(m) = bundled {
        return Ok(*m);
    }
    let bytes = std::fs::read(name).map_err(|e| format!("cannot read model {name}: {e}"))?;
    Ok(Model {
        path: Box::leak(name.to_string().into_boxed_str()),
        kind: "from file",
        bytes: Box::leak(bytes.into_boxed_slice()),
    })
}

fn parse_report(args: &[String]) -> Result<Report, String> {
    let mut it = args.iter();
    let mut r = Report {
        profile: &profile::PROFILES[1],
        word: sign::WORD.to_string(),
        language: None,
        model: MODELS[0],
        lod: 0,
        json: false,
        qemu: false,
    };
    let mut named = false;
    while let Some(flag) = it.next() {
        match flag.as_str() {
            "--profile" => {
                let name = value(&mut it, flag)?;
                r.profile = profile::find(name).ok_or(format!(
                    "unknown profile {name}; known: {}",
                    profile::names()
                ))?;
                named = true;
            }
            "--text" => r.word = value(&mut it, flag)?.to_string(),
            "--model" => r.model = model(value(&mut it, flag)?)?,
            "--language" => r.language = Some(value(&mut it, flag)?.to_string()),
            "--lod" => {
                let v = value(&mut it, flag)?;
                r.lod = v
                    .parse()
                    .map_err(|_| format!("--lod takes a number, not {v}"))?;
            }
            "--json" => r.json = true,
            "--qemu" => r.qemu = true,
            other => return Err(format!("unknown argument {other}\n{}", crate::USAGE)),
        }
    }
    if !named {
        return Err(format!(
            "--profile NAME is required; known: {}",
            profile::names()
        ));
    }
    Ok(r)
}

/// Runs the command in `args` (not empty).
pub fn run(args: &[String]) -> Result<ExitCode, String> {
    if matches!(args.first().map(String::as_str), Some("--help" | "-h")) {
        println!("{}\nprofiles: {}", crate::USAGE, profile::names());
        return Ok(ExitCode::SUCCESS);
    }
    let rest = args.get(1..).unwrap_or(&[]);
    match args.first().map(String::as_str) {
        Some("budget") => return budget_table(rest),
        Some("update") => return update_command(rest),
        Some("boot") => return boot_command(rest),
        _ => {}
    }
    let r = parse_report(args)?;
    let verified =
        stgt_weights::signed::verify(r.model.bytes, &stgt_weights::model::FORMAT, &trust::TRUST)
            .map_err(|e| format!("model {}: {e}", r.model.path))?;
    if r.json {
        eprintln!("firmware-sim: {}", trust::describe());
    } else {
        println!(
            "{}; model {}",
            trust::describe(),
            describe_verified(&verified)
        );
    }
    let counts = if r.qemu { qemu_counts() } else { Vec::new() };
    let m = budget::measure(r.model, r.language.as_deref(), &r.word, r.lod)?;
    let q = qemu::for_model(&counts, m.model.bytes.len());
    if r.qemu && !counts.is_empty() && q.is_none() {
        eprintln!(
            "firmware-sim: QEMU: no Cortex-M7 image embeds {}",
            m.model.path
        );
    }
    let m = budget::on_target(&m, r.profile, q);
    let e = Estimate::new(&m, r.profile);
    if r.json {
        println!("{}", e.json(q));
    } else {
        println!("{e}");
    }
    if let Some(c) = q {
        // With --json the counts are in the object; the comparison is still checked.
        match budget::beside_qemu(&e, c) {
            Ok(lines) if !r.json => println!("{lines}"),
            Ok(_) => {}
            Err(lines) => {
                eprintln!("{lines}");
                return Err("the QEMU count left the stated agreement band".to_string());
            }
        }
    }
    verdict(&m, &e)
}

/// The Cortex-M7 images' counts, or none after saying loudly why.
fn qemu_counts() -> Vec<qemu::Counts> {
    qemu::run().unwrap_or_else(|why| {
        eprintln!("firmware-sim: QEMU instruction counts SKIPPED: {why}");
        Vec::new()
    })
}

/// Failure if the device path allocated or the profile cannot hold the configuration.
pub(crate) fn verdict(m: &Measured, e: &Estimate<'_>) -> Result<ExitCode, String> {
    if m.heap_calls != 0 {
        return Err(format!(
            "the device path made {} heap allocations after start-up (must be 0)",
            m.heap_calls
        ));
    }
    match e.overflow_line() {
        Some(line) => Err(line),
        None => Ok(ExitCode::SUCCESS),
    }
}

const BUDGET_USAGE: &str = "usage: firmware-sim budget [--markdown] [--text TEXT] [--qemu]\n\
     Measures every bundled model at every level of detail signing TEXT (default BERLIN; a \
     sentence is decoded word by word) and \
     reports flash, RAM and cycles per frame on every device profile: a plain table, or with \
     --markdown the README's. --qemu runs the Cortex-M7 images firmware-sim/m7/run.sh builds under \
     QEMU, adds their instruction counts and fails if a count leaves its agreement band.";

/// `budget [--markdown] [--text TEXT]`: every bundled model and level of detail on every profile.
fn budget_table(args: &[String]) -> Result<ExitCode, String> {
    let mut markdown = false;
    let mut qemu = false;
    let mut word = sign::WORD.to_string();
    let mut it = args.iter();
    while let Some(flag) = it.next() {
        match flag.as_str() {
            "--markdown" => markdown = true,
            "--qemu" => qemu = true,
            "--text" => word = value(&mut it, flag)?.to_string(),
            "--help" | "-h" => {
                println!("{BUDGET_USAGE}");
                return Ok(ExitCode::SUCCESS);
            }
            other => return Err(format!("unknown argument {other}\n{BUDGET_USAGE}")),
        }
    }
    let lods = stgt_weights::avatar::AvatarView::parse(stgt_firmware::avatar::AVATAR)
        .map_err(|e| format!("avatar rejected: {e}"))?
        .lod_count();
    let mut measured = Vec::new();
    for model in MODELS {
        for lod in 0..lods {
            measured.push(budget::measure(model, None, &word, lod)?);
        }
    }
    let counts = if qemu { qemu_counts() } else { Vec::new() };
    if markdown {
        println!("{}", budget::MARKDOWN_HEADER);
    }
    for p in &profile::PROFILES {
        for m in &measured {
            let q = qemu::for_model(&counts, m.model.bytes.len());
            let m = budget::on_target(m, p, q);
            let e = Estimate::new(&m, p);
            if markdown {
                println!("{}", budget::markdown_row(&e));
            } else {
                println!("{e}\n");
            }
        }
    }
    if !counts.is_empty() {
        println!("\n{}", budget::qemu_table(&measured, &counts)?);
    }
    let allocated: usize = measured.iter().map(|m| m.heap_calls).sum();
    if allocated != 0 {
        return Err(format!(
            "the device path made {allocated} heap allocations after start-up (must be 0)"
        ));
    }
    Ok(ExitCode::SUCCESS)
}

/// The flash of the simulated kiosk: a model region of 768 KiB and an avatar region of 1 MiB per
/// slot (the bundled files are 298 KB and 558 KB), two record sectors in front.
fn kiosk_layout() -> Layout {
    Layout::new(768 << 10, 1 << 20)
}

fn describe_verified(v: &stgt_weights::signed::Verified) -> String {
    match v {
        stgt_weights::signed::Verified::Signed {
            key_id,
            content_version,
        } => format!("signed by key {key_id}, content version {content_version}"),
        stgt_weights::signed::Verified::Unverified => "not verified".to_string(),
    }
}

/// Reads the flash image at `path`, or an erased one if there is none yet.
fn read_flash(path: &str, layout: &Layout) -> Result<SimFlash, String> {
    let mut flash = SimFlash::new(layout.len());
    match std::fs::read(path) {
        Ok(bytes) if bytes.len() == layout.len() => flash.mem = bytes,
        Ok(bytes) => {
            return Err(format!(
                "{path} is {} bytes, not a flash image of this layout ({} bytes)",
                bytes.len(),
                layout.len()
            ));
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(format!("cannot read flash image {path}: {e}")),
    }
    Ok(flash)
}

/// Writes the image through a temporary beside it, so an interrupted write keeps the old one.
fn write_flash(path: &str, flash: &SimFlash) -> Result<(), String> {
    let tmp = format!("{path}.partial");
    std::fs::write(&tmp, flash.bytes())
        .and_then(|()| std::fs::rename(&tmp, path))
        .map_err(|e| format!("cannot write flash image {path}: {e}"))
}

fn read_file(what: &str, path: &str) -> Result<Vec<u8>, String> {
    std::fs::read(path).map_err(|e| format!("cannot read {what} {path}: {e}"))
}

/// Prints what `flash` boots; failure if nothing does.
fn report_boot(flash: &SimFlash, layout: &Layout) -> Result<ExitCode, String> {
    let b = update::boot(flash, layout, &trust::TRUST).map_err(|e| format!("boot: {e}"))?;
    println!(
        "boot: slot {} (record sequence {}): model {} ({} bytes), avatar {} ({} bytes)",
        b.record.slot,
        b.record.sequence,
        describe_verified(&b.verified[0]),
        b.model.len(),
        describe_verified(&b.verified[1]),
        b.avatar.len(),
    );
    Ok(ExitCode::SUCCESS)
}

const UPDATE_USAGE: &str = "usage: firmware-sim update --flash IMAGE --model FILE.stgt --avatar FILE.stga [--cut-after BYTES]\n\
     \x20      firmware-sim boot --flash IMAGE\n\
     Installs a model and avatar into the inactive A/B slot of a simulated flash image (created \
     erased if missing), verifies them there under this build's trust and commits the switch; \
     --cut-after cuts the power after that many bytes erased or programmed. `boot` says what the \
     image boots. Build with STGT_TRUSTED_KEY=<64 hex digits of the .pub file> to accept only \
     files sealed by that key (host-tools seal).";

/// `update --flash IMAGE --model M --avatar A [--cut-after BYTES]`.
fn update_command(args: &[String]) -> Result<ExitCode, String> {
    let (mut image, mut model, mut avatar, mut cut) = (None, None, None, None);
    let mut it = args.iter();
    while let Some(flag) = it.next() {
        match flag.as_str() {
            "--help" | "-h" => {
                println!("{UPDATE_USAGE}");
                return Ok(ExitCode::SUCCESS);
            }
            "--flash" => image = Some(value(&mut it, flag)?),
            "--model" => model = Some(value(&mut it, flag)?),
            "--avatar" => avatar = Some(value(&mut it, flag)?),
            "--cut-after" => {
                let v = value(&mut it, flag)?;
                cut = Some(
                    v.parse::<usize>()
                        .map_err(|_| format!("--cut-after takes a byte count, not {v}"))?,
                );
            }
            other => return Err(format!("unknown argument {other}\n{UPDATE_USAGE}")),
        }
    }
    let missing = |f: &str| format!("update needs {f}\n{UPDATE_USAGE}");
    let image = image.ok_or_else(|| missing("--flash IMAGE"))?;
    let model = read_file("model", model.ok_or_else(|| missing("--model FILE"))?)?;
    let avatar = read_file("avatar", avatar.ok_or_else(|| missing("--avatar FILE"))?)?;
    let layout = kiosk_layout();
    let mut flash = read_flash(image, &layout)?;
    flash.budget = cut;
    println!("firmware-sim: {}", trust::describe());
    let result = update::install(&mut flash, &layout, &trust::TRUST, &model, &avatar);
    write_flash(image, &flash)?;
    match result {
        Ok(r) => println!(
            "update: committed slot {} (record sequence {}), model version {}, avatar version {}",
            r.slot, r.sequence, r.model_version, r.avatar_version
        ),
        Err(e) => println!("update: not installed: {e}"),
    }
    let booted = report_boot(&flash, &layout);
    match (result, booted) {
        (Ok(_), b) => b,
        (Err(e), Ok(_)) => Err(format!(
            "update not committed ({e}); the device runs what it ran before"
        )),
        (Err(e), Err(b)) => Err(format!("update not committed ({e}), and {b}")),
    }
}

/// `boot --flash IMAGE`.
fn boot_command(args: &[String]) -> Result<ExitCode, String> {
    let image = match args {
        [flag, path] if flag == "--flash" => path,
        [flag] if flag == "--help" || flag == "-h" => {
            println!("{UPDATE_USAGE}");
            return Ok(ExitCode::SUCCESS);
        }
        _ => return Err(format!("boot needs --flash IMAGE\n{UPDATE_USAGE}")),
    };
    let layout = kiosk_layout();
    let flash = read_flash(image, &layout)?;
    println!("firmware-sim: {}", trust::describe());
    report_boot(&flash, &layout)
}
