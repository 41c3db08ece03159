//! The hostile-user matrix over the commands that read files: a missing file, a wrong
//! format, a truncated file, an unknown gloss, an output that is a directory or cannot be created,
//! an output that is an input, arguments that mean nothing. Each must exit non-zero with one line
//! that names the file and the problem, and leave nothing behind.

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;

use common::{BIN, fails, root};

fn scratch(name: &str) -> PathBuf {
    common::scratch_with_checkpoint(&format!("cli-{name}"))
}

#[test]
fn pose_info_and_convert() {
    let d = scratch("pose");
    std::fs::write(d.join("text.pose"), "not a pose file at all").unwrap();
    let bytes = std::fs::read(d.join("clip.pose")).unwrap();
    std::fs::write(d.join("cut.pose"), &bytes[..bytes.len() / 2]).unwrap();
    std::fs::create_dir(d.join("outdir")).unwrap();
    fails(
        &d,
        &["pose", "info", "none.pose"],
        &["none.pose", "No such file"],
    );
    fails(
        &d,
        &["pose", "info", "text.pose"],
        &["text.pose", "not a readable .pose"],
    );
    fails(
        &d,
        &["pose", "info", "cut.pose"],
        &["cut.pose", "truncated"],
    );
    fails(
        &d,
        &["pose", "info", "clip.pose", "--dump-json", "clip.pose"],
        &["refusing to write clip.pose: it is the input clip.pose"],
    );
    fails(
        &d,
        &["pose", "convert", "clip.pose", "--out", "./clip.pose"],
        &["refusing to write ./clip.pose: it is the input clip.pose"],
    );
    std::fs::hard_link(d.join("clip.pose"), d.join("outdir/link.pose")).unwrap();
    fails(
        &d,
        &["pose", "convert", "clip.pose", "--out", "outdir/link.pose"],
        &["refusing to write outdir/link.pose"],
    );
    fails(
        &d,
        &["pose", "convert", "clip.pose", "--out", "outdir"],
        &["outdir is a directory"],
    );
    fails(
        &d,
        &[
            "pose",
            "convert",
            "clip.pose",
            "--out",
            "missing/dir/x.pose",
        ],
        &["missing/dir/x.pose"],
    );
    fails(
        &d,
        &["pose", "convert", "cut.pose", "--out", "x.pose"],
        &["cut.pose", "truncated"],
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn infer() {
    let d = scratch("infer");
    std::fs::create_dir(d.join("outdir")).unwrap();
    let base = ["infer", "--checkpoint", "ckpt", "--glosses", "A B"];
    let with = |extra: &[&'static str]| -> Vec<&'static str> {
        base.iter().copied().chain(extra.iter().copied()).collect()
    };
    fails(
        &d,
        &[
            "infer",
            "--checkpoint",
            "none",
            "--glosses",
            "A",
            "--out",
            "x.pose",
        ],
        &["none/config.json"],
    );
    fails(
        &d,
        &[
            "infer",
            "--checkpoint",
            "ckpt",
            "--glosses",
            "A QQ",
            "--out",
            "x.pose",
        ],
        &["unknown gloss \"QQ\""],
    );
    fails(
        &d,
        &with(&["--out", "ckpt/model.safetensors"]),
        &["refusing to write ckpt/model.safetensors: it is the input ckpt/model.safetensors"],
    );
    fails(&d, &with(&["--out", "outdir"]), &["outdir is a directory"]);
    fails(
        &d,
        &with(&["--out", "x.pose", "--stop-at", "NaN"]),
        &["NaN is not a finite number"],
    );
    fails(
        &d,
        &with(&["--out", "x.pose", "--stop-at", "inf"]),
        &["inf is not a finite number"],
    );
    fails(
        &d,
        &with(&["--out", "x.pose", "--max-frames", "3200"]),
        &["3200 is outside 1..=1000"],
    );
    fails(
        &d,
        &with(&["--out", "x.pose", "--max-frames", "0"]),
        &["0 is outside 1..=1000"],
    );
    let long = "A ".repeat(300);
    fails(
        &d,
        &[
            "infer",
            "--checkpoint",
            "ckpt",
            "--glosses",
            &long,
            "--out",
            "x.pose",
        ],
        &["300 glosses: a float decode takes 1..=256"],
    );
    // A truncated weights file and a meta.json of the wrong format name their file.
    let w = d.join("ckpt/model.safetensors");
    let bytes = std::fs::read(&w).unwrap();
    std::fs::write(&w, &bytes[..bytes.len() / 2]).unwrap();
    fails(&d, &with(&["--out", "x.pose"]), &["ckpt/model.safetensors"]);
    std::fs::write(&w, &bytes).unwrap();
    std::fs::write(d.join("ckpt/meta.json"), "[1, 2]").unwrap();
    fails(&d, &with(&["--out", "x.pose"]), &["ckpt/meta.json"]);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn convert_weights_eval_check_and_graph() {
    let d = scratch("convert");
    fails(
        &d,
        &[
            "convert-weights",
            "--checkpoint",
            "ckpt",
            "--calibration",
            "none",
            "--out",
            "ckpt/model.safetensors",
        ],
        &["refusing to write ckpt/model.safetensors: it is the input ckpt/model.safetensors"],
    );
    fails(
        &d,
        &[
            "convert-weights",
            "--checkpoint",
            "ckpt",
            "--calibration",
            "none",
            "--out",
            "m.stgt",
            "--counter-stop",
            "NaN",
        ],
        &["NaN is not a finite number"],
    );
    fails(
        &d,
        &[
            "eval",
            "--data",
            "none",
            "--checkpoint",
            "ckpt",
            "--stop-at=-inf",
        ],
        &["-inf is not a finite number"],
    );
    fails(
        &d,
        &[
            "eval",
            "--data",
            "none",
            "--checkpoint",
            "ckpt",
            "--max-frames",
            "100000",
        ],
        &["100000 is outside 1..=1000"],
    );
    fails(&d, &["eval", "--data", "none"], &["none"]);
    fails(
        &d,
        &[
            "check",
            "--model",
            "none.stgt",
            "--checkpoint",
            "ckpt",
            "--data",
            "none",
        ],
        &["none.stgt"],
    );
    fails(&d, &["graph", "--pe", "0"], &["0 is outside 1..=49"]);
    let _ = std::fs::remove_dir_all(&d);
}

/// `bench skin` over no timed frames has no median to report: refused up front, not a table of
/// NaN (the avatar and clip are real, so nothing else can be what fails).
#[test]
fn bench_skin() {
    let d = scratch("bench");
    let avatar = root().join("assets/avatar.stga");
    let (avatar, clip) = (avatar.to_str().unwrap(), "clip.pose");
    fails(
        &d,
        &[
            "bench", "skin", "--avatar", avatar, "--pose", clip, "--frames", "0", "--warmup", "0",
        ],
        &["--frames must be at least 1"],
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// `render` and `sign`: an output that is an input, or one path given for two outputs, is refused
/// before anything is read or written (the input stays as it was).
#[test]
fn render_and_sign_outputs() {
    let d = scratch("draw");
    let model = root().join("models/default.stgt");
    let avatar = root().join("assets/avatar.stga");
    let (model, avatar) = (model.to_str().unwrap(), avatar.to_str().unwrap());
    std::fs::copy(avatar, d.join("avatar.stga")).unwrap();
    // A GIF or glTF output is named for what it holds, so an input is reached through a link.
    fails(
        &d,
        &["render", "--pose", "clip.pose", "--out", "clip.pose"],
        &[
            "invalid value 'clip.pose'",
            "an animated GIF (*.gif) or an animated PNG",
        ],
    );
    std::os::unix::fs::symlink("clip.pose", d.join("clip.gif")).unwrap();
    std::os::unix::fs::symlink("avatar.stga", d.join("avatar.glb")).unwrap();
    std::os::unix::fs::symlink("avatar.stga", d.join("avatar.gif")).unwrap();
    fails(
        &d,
        &["render", "--pose", "clip.pose", "--out", "clip.gif"],
        &["refusing to write clip.gif: it is the input clip.pose"],
    );
    fails(
        &d,
        &[
            "render",
            "--pose",
            "clip.pose",
            "--avatar",
            "avatar.stga",
            "--gltf",
            "avatar.glb",
        ],
        &["refusing to write avatar.glb"],
    );
    fails(
        &d,
        &[
            "render",
            "--pose",
            "clip.pose",
            "--avatar",
            "avatar.stga",
            "--out",
            "x.gif",
            "--gltf",
            "x.gif",
        ],
        &[
            "invalid value 'x.gif'",
            "a binary glTF (*.glb): name the file so",
        ],
    );
    fails(
        &d,
        &[
            "sign",
            "--text",
            "AB",
            "--model",
            model,
            "--avatar",
            "avatar.stga",
            "--out",
            "avatar.gif",
        ],
        &["refusing to write avatar.gif: it is the input"],
    );
    fails(
        &d,
        &[
            "sign", "--text", "AB", "--model", model, "--avatar", avatar, "--pose", "a.gif",
            "--out", "a.gif",
        ],
        &["refusing to write a.gif twice"],
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// `import-avatar` without `--out` once replaced the bundled `assets/avatar.stga`: an existing
/// file is refused before the wheel is fetched, unless `--force`.
#[test]
fn import_avatar_replaces_an_existing_file_only_with_force() {
    let d = scratch("import");
    std::fs::create_dir_all(d.join("assets")).unwrap();
    std::fs::copy(
        root().join("assets/avatar.stga"),
        d.join("assets/avatar.stga"),
    )
    .unwrap();
    fails(
        &d,
        &["import-avatar"],
        &["assets/avatar.stga exists", "--force"],
    );
    fails(
        &d,
        &["import-avatar", "--wheel", "none.whl", "--out", "clip.pose"],
        &["clip.pose exists", "--force"],
    );
    // With --force the refusal is gone: the next error is the missing wheel.
    fails(
        &d,
        &["import-avatar", "--force", "--wheel", "none.whl"],
        &["none.whl"],
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// `sign` outside the repository root once failed ("reading model models/default.stgt: No such
/// file or directory"): the bundled defaults are found above the executable or under STGT_HOME.
#[test]
fn sign_finds_the_bundled_model_and_avatar_from_any_folder() {
    let d = scratch("anywhere");
    let sign = |home: Option<&Path>| {
        let mut c = Command::new(BIN);
        c.args(["sign", "--text", "AB", "--size", "64x48", "--out", "ab.gif"])
            .current_dir(&d)
            .env_remove("STGT_HOME");
        if let Some(h) = home {
            c.env("STGT_HOME", h);
        }
        c.output().unwrap()
    };
    let root = root().canonicalize().unwrap();
    if Path::new(BIN).canonicalize().unwrap().starts_with(&root) {
        let out = sign(None);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(
            std::fs::read(d.join("ab.gif"))
                .unwrap()
                .starts_with(b"GIF89a")
        );
        std::fs::remove_file(d.join("ab.gif")).unwrap();
    }
    let out = sign(Some(&root));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(d.join("ab.gif").exists());
    let out = sign(Some(&d));
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.starts_with("error: --model: models/default.stgt is not in STGT_HOME="),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// `train` as the README writes it once ran about 1 s a step on two cores (candle's thread pool,
/// glibc returning its buffers) and printed nothing for minutes: it now sets one thread and the
/// malloc tunables itself, says so, and reports its first step; a variable the user set wins.
#[test]
fn train_sets_its_fast_settings_and_reports_the_first_step() {
    let d = scratch("train-defaults");
    common::smoke_corpus_in(&d, "data");
    let train = |out: &str, threads: Option<&str>| {
        let mut c = Command::new(BIN);
        c.args([
            "train", "--data", "data", "--steps", "2", "--out", out, "--config",
        ])
        .arg(root().join("configs/models/tiny.json"))
        .current_dir(&d)
        .env_remove("RAYON_NUM_THREADS")
        .env_remove("GLIBC_TUNABLES");
        if let Some(t) = threads {
            c.env("RAYON_NUM_THREADS", t);
        }
        let o = c.output().unwrap();
        let (stdout, stderr) = (
            String::from_utf8_lossy(&o.stdout).into_owned(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        );
        assert!(o.status.success(), "{stderr}");
        (stdout, stderr)
    };
    let (stdout, stderr) = train("run", None);
    assert!(
        stderr.contains("train: RAYON_NUM_THREADS=1, glibc malloc tuned for candle"),
        "{stderr}"
    );
    assert!(stdout.starts_with("step 1: loss "), "{stdout}");
    assert!(stdout.contains("trained 2 steps"), "{stdout}");
    let (_, stderr) = train("run2", Some("2"));
    assert!(stderr.contains("train: RAYON_NUM_THREADS=2,"), "{stderr}");
    let _ = std::fs::remove_dir_all(&d);
}
