//! The simulator's command line as an operator meets it: a closed stdout (`| head`) ends each
//! report quietly, and the update commands explain themselves.

use std::os::unix::process::ExitStatusExt;
use std::process::{Command, Output, Stdio};

const BIN: &str = env!("CARGO_BIN_EXE_firmware-sim");

/// Runs the simulator with `args`, its stdout a pipe whose reader is already closed.
fn with_closed_stdout(args: &[&str]) -> Output {
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    Command::new(BIN)
        .args(args)
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
        .stdout(writer)
        .stderr(Stdio::piped())
        .output()
        .unwrap()
}

#[test]
fn a_closed_stdout_ends_every_report_quietly() {
    for args in [
        &["budget"][..],
        &["--profile", "stm32h7", "--json"],
        &["--profile", "imxrt1170"],
        &[],
    ] {
        let out = with_closed_stdout(args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
        assert_eq!(
            out.status.signal(),
            Some(13),
            "{args:?}: {:?} {stderr}",
            out.status
        );
    }
}

/// `budget --help` once answered "unknown argument --help".
#[test]
fn budget_explains_itself() {
    let out = Command::new(BIN)
        .args(["budget", "--help"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.starts_with("usage: firmware-sim budget") && text.contains("--markdown"),
        "{text}"
    );
    let out = Command::new(BIN)
        .args(["budget", "--nope"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.starts_with("firmware-sim: unknown argument --nope\nusage: firmware-sim budget"),
        "{err}"
    );
}

#[test]
fn update_and_boot_explain_themselves() {
    for args in [&["update", "--help"][..], &["boot", "--help"]] {
        let out = Command::new(BIN).args(args).output().unwrap();
        assert!(out.status.success());
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            text.contains("STGT_TRUSTED_KEY") && text.contains("--cut-after"),
            "{text}"
        );
    }
    let out = Command::new(BIN)
        .args(["update", "--model", "x"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("update needs --flash IMAGE"));
}

/// The report once said "real time" just above "DOES NOT FIT", and its JSON `ram` parts did not add
/// up to `total` (the stack was missing).
#[test]
fn a_report_that_does_not_fit_says_so_first_and_its_ram_adds_up() {
    // 192 KiB of SRAM: no model and avatar of ours will fit it.
    let args = ["--profile", "stm32f4", "--text", "BERLIN", "--lod", "2"];
    let out = Command::new(BIN).args(args).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let verdict = text
        .find("  DOES NOT FIT: ")
        .expect("the report of a part too small");
    let playback = text.find("  playback at").unwrap();
    assert!(verdict < playback, "{text}");
    assert!(text.contains(", if it fitted: "), "{text}");
    let out = Command::new(BIN).args(args).arg("--json").output().unwrap();
    let json = String::from_utf8_lossy(&out.stdout);
    let ram = json
        .split("\"ram\":{")
        .nth(1)
        .unwrap()
        .split('}')
        .next()
        .unwrap();
    let field = |name: &str| -> usize {
        let at = ram.find(&format!("\"{name}\":")).unwrap() + name.len() + 3;
        ram[at..].split(',').next().unwrap().parse().unwrap()
    };
    let parts = [
        "decoder",
        "view",
        "avatar",
        "framebuffer",
        "ik",
        "stack",
        "decoded_frames",
    ];
    assert_eq!(
        parts.iter().map(|p| field(p)).sum::<usize>(),
        field("total"),
        "{ram}"
    );
    assert!(field("stack") > 0, "{ram}");
}
