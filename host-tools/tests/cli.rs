//! The hostile-user matrix over the commands that read files: a missing file, a wrong
//! format, a truncated file, an unknown gloss, an output that is a directory or cannot be created,
//! an output that is an input, arguments that mean nothing. Each must exit non-zero with one line
//! that names the file and the problem, and leave nothing behind.

use std::path::PathBuf;

mod common;

use common::{fails, root};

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
    fails(
        &d,
        &["render", "--pose", "clip.pose", "--out", "clip.pose"],
        &["refusing to write clip.pose: it is the input clip.pose"],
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
            "avatar.stga",
        ],
        &["refusing to write avatar.stga"],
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
            "x",
            "--gltf",
            "x",
        ],
        &["refusing to write x twice"],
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
            "avatar.stga",
        ],
        &["refusing to write avatar.stga: it is the input"],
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
