//! The two commands beside the bare bring-up: the profile report and the budget table.

use std::process::ExitCode;

use crate::budget::{self, Estimate, MODELS, Measured, Model};
use crate::{profile, qemu, sign};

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
            "--text" => r.word = value(&mut it, flag)?.to_uppercase(),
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
    if args.first().map(String::as_str) == Some("budget") {
        return budget_table(args.get(1..).unwrap_or(&[]));
    }
    let r = parse_report(args)?;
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

/// `budget [--markdown] [--text WORD]`: every bundled model and level of detail on every profile.
fn budget_table(args: &[String]) -> Result<ExitCode, String> {
    let mut markdown = false;
    let mut qemu = false;
    let mut word = sign::WORD.to_string();
    let mut it = args.iter();
    while let Some(flag) = it.next() {
        match flag.as_str() {
            "--markdown" => markdown = true,
            "--qemu" => qemu = true,
            "--text" => word = value(&mut it, flag)?.to_uppercase(),
            other => return Err(format!("unknown argument {other}\n{}", crate::USAGE)),
        }
    }
    let lods = stgt_weights::avatar::AvatarView::parse(crate::avatar::AVATAR)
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
