//! The second hostile-input round (issue 29): outputs that are special files or links, outputs
//! that are files a command reads without naming them, and a closed stdout. Every node and link
//! here is made by the test in its own scratch folder, never the system's `/dev`.

use std::io::Read;
use std::os::unix::fs::FileTypeExt;
use std::os::unix::process::ExitStatusExt;
use std::path::Path;
use std::process::{Command, Output, Stdio};

mod common;

use common::{BIN, fails, root, scratch_with_checkpoint};

fn run(dir: &Path, args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .output()
        .unwrap()
}

fn ok(dir: &Path, args: &[&str]) {
    let out = run(dir, args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A float decode of the scratch checkpoint `ckpt` to `x.pose`.
const INFER_AB: [&str; 7] = [
    "infer",
    "--checkpoint",
    "ckpt",
    "--word",
    "AB",
    "--out",
    "x.pose",
];

fn bundled(path: &str) -> String {
    root().join(path).to_string_lossy().into_owned()
}

/// `render` of the fixture clip: a short command with one GIF output.
fn render_to(out: &str) -> Vec<String> {
    let avatar = bundled("assets/avatar.stga");
    [
        "render",
        "--pose",
        "clip.pose",
        "--avatar",
        &avatar,
        "--panels",
        "avatar",
        "--out",
        out,
    ]
    .map(String::from)
    .to_vec()
}

fn strs(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

fn is_symlink(path: &Path) -> bool {
    path.symlink_metadata()
        .is_ok_and(|m| m.file_type().is_symlink())
}

#[test]
fn a_symlinked_output_keeps_its_link_and_writes_its_target() {
    let dir = scratch_with_checkpoint("hostile-link");
    std::os::unix::fs::symlink("real.gif", dir.join("link.gif")).unwrap();
    // Dangling at first: the target is created through the link.
    ok(&dir, &strs(&render_to("link.gif")));
    assert!(is_symlink(&dir.join("link.gif")));
    let gif = std::fs::read(dir.join("real.gif")).unwrap();
    assert!(gif.starts_with(b"GIF89a"));
    // And again over the existing target: still a link, the target replaced whole.
    std::fs::write(dir.join("real.gif"), b"old").unwrap();
    ok(&dir, &strs(&render_to("link.gif")));
    assert!(is_symlink(&dir.join("link.gif")));
    assert_eq!(std::fs::read(dir.join("real.gif")).unwrap(), gif);
}

fn mkfifo(path: &Path) {
    let st = Command::new("mkfifo").arg(path).status().unwrap();
    assert!(st.success(), "mkfifo {}", path.display());
}

#[test]
fn a_fifo_output_is_written_through_and_stays_a_fifo() {
    let dir = scratch_with_checkpoint("hostile-fifo");
    let fifo = dir.join("out.gif");
    mkfifo(&fifo);
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || {
            let mut bytes = Vec::new();
            std::fs::File::open(&fifo)
                .unwrap()
                .read_to_end(&mut bytes)
                .unwrap();
            bytes
        })
    };
    ok(&dir, &strs(&render_to("out.gif")));
    // First: a FIFO replaced by a file would leave the reader blocked for ever.
    assert!(fifo.symlink_metadata().unwrap().file_type().is_fifo());
    let bytes = reader.join().unwrap();
    assert!(bytes.starts_with(b"GIF89a") && bytes.last() == Some(&0x3b));
}

#[test]
fn a_character_device_output_is_written_through_and_stays_a_device() {
    let dir = scratch_with_checkpoint("hostile-chardev");
    let node = dir.join("null");
    // The null device's numbers (1, 3), made here: root only (CI runs as root).
    let made = Command::new("mknod")
        .arg(&node)
        .args(["c", "1", "3"])
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !made {
        let root_user = Command::new("id").arg("-u").output().unwrap().stdout == b"0\n";
        assert!(!root_user, "mknod failed as root");
        eprintln!("not root: no device node can be made, skipping");
        return;
    }
    ok(&dir, &strs(&render_to("null")));
    let (model, avatar) = (
        bundled("models/default.stgt"),
        bundled("assets/avatar.stga"),
    );
    ok(
        &dir,
        &[
            "sign", "--text", "AB", "--model", &model, "--avatar", &avatar, "--out", "null",
            "--pose", "null",
        ],
    );
    assert!(
        node.symlink_metadata()
            .unwrap()
            .file_type()
            .is_char_device()
    );
}

#[test]
fn a_socket_output_is_refused() {
    let dir = scratch_with_checkpoint("hostile-socket");
    let _listener = std::os::unix::net::UnixListener::bind(dir.join("sock")).unwrap();
    fails(&dir, &strs(&render_to("sock")), &["sock", "socket"]);
}

#[test]
fn no_file_of_a_float_checkpoint_can_be_an_output() {
    let dir = scratch_with_checkpoint("hostile-ckpt");
    // Any file in the folder, not only the three the loader reads (outputs are named for their
    // format, so these two are a user's files kept beside the checkpoint).
    std::fs::write(dir.join("ckpt/preview.glb"), b"glTF").unwrap();
    std::fs::write(dir.join("ckpt/preview.gif"), b"GIF89a").unwrap();
    for (flag, file) in [
        ("--pose", "ckpt/model.safetensors"),
        ("--gltf", "ckpt/preview.glb"),
    ] {
        fails(
            &dir,
            &[
                "sign", "--text", "AB", "--float", "ckpt", "--out", "x.gif", flag, file,
            ],
            &["refusing to write", file, "inside the input folder ckpt"],
        );
    }
    fails(
        &dir,
        &[
            "sign",
            "--text",
            "AB",
            "--float",
            "ckpt",
            "--out",
            "ckpt/preview.gif",
        ],
        &[
            "refusing to write",
            "ckpt/preview.gif",
            "inside the input folder ckpt",
        ],
    );
    // Through another spelling of the folder too.
    fails(
        &dir,
        &[
            "infer",
            "--checkpoint",
            "./ckpt/",
            "--word",
            "AB",
            "--out",
            "ckpt/meta.json",
        ],
        &["refusing to write", "ckpt/meta.json"],
    );
}

#[test]
fn no_calibration_sample_can_be_the_converted_model() {
    let dir = scratch_with_checkpoint("hostile-calib");
    let train = dir.join("data/train");
    std::fs::create_dir_all(&train).unwrap();
    std::fs::copy(dir.join("clip.pose"), train.join("X.pose")).unwrap();
    std::fs::write(dir.join("data/manifest.json"), b"{}").unwrap();
    fails(
        &dir,
        &[
            "convert-weights",
            "--checkpoint",
            "ckpt",
            "--calibration",
            "data",
            "--out",
            "data/train/X.pose",
        ],
        &["refusing to write", "inside the input folder data"],
    );
}

/// Runs `program args` with stdout a pipe whose reader is already closed.
fn with_closed_stdout(program: &str, args: &[&str]) -> Output {
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    Command::new(program)
        .args(args)
        .current_dir(root())
        .stdout(writer)
        .stderr(Stdio::piped())
        .output()
        .unwrap()
}

fn ends_quietly(out: &Output, what: &str) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{what}: {stderr}");
    assert!(
        out.status.success() || out.status.signal() == Some(13),
        "{what}: {:?} {stderr}",
        out.status
    );
}

#[test]
fn a_closed_stdout_ends_each_printing_command_quietly() {
    let clip = "tests/fixtures/lexicon/gsg/fs-sts1f3a2eb6d75b93ce23466508bd83b573.pose";
    for args in [
        vec!["pose", "info", clip],
        vec!["pose", "info", clip, "--dump-json", "-"],
        vec!["graph", "--stats"],
        vec!["graph", "--pe", "8"],
    ] {
        ends_quietly(&with_closed_stdout(BIN, &args), &args.join(" "));
    }
}

/// `eval --json` prints only at the end, after decoding a corpus: the broken pipe comes late, and
/// must end it by the signal too (not an error, not a panic).
#[test]
fn eval_json_into_a_closed_stdout_ends_by_sigpipe() {
    let dir = scratch_with_checkpoint("hostile-eval-pipe");
    common::smoke_corpus_in(&dir, "data");
    let (data, ckpt) = (dir.join("data"), dir.join("ckpt"));
    let args = [
        "eval",
        "--data",
        data.to_str().unwrap(),
        "--checkpoint",
        ckpt.to_str().unwrap(),
        "--max-frames",
        "10",
        "--json",
    ];
    let out = with_closed_stdout(BIN, &args);
    ends_quietly(&out, "eval --json");
    assert_eq!(
        out.status.signal(),
        Some(13),
        "eval --json never wrote: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn the_symlink_resolution_stops_on_a_loop() {
    let dir = scratch_with_checkpoint("hostile-loop");
    std::os::unix::fs::symlink("b.gif", dir.join("a.gif")).unwrap();
    std::os::unix::fs::symlink("a.gif", dir.join("b.gif")).unwrap();
    let out = run(&dir, &strs(&render_to("a.gif")));
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("symbolic links"), "{stderr}");
}

#[test]
fn sign_refuses_unbounded_speed_text_and_frames_before_allocating() {
    let dir = scratch_with_checkpoint("hostile-bounds");
    let (model, avatar) = (
        bundled("models/default.stgt"),
        bundled("assets/avatar.stga"),
    );
    let sign = |extra: &[&str], want: &[&str]| {
        let mut args = vec![
            "sign", "--model", &model, "--avatar", &avatar, "--out", "x.gif",
        ];
        args.extend_from_slice(extra);
        fails(&dir, &args, want);
    };
    // 1e-30 panicked (capacity overflow), 1e-9 aborted (42 TB), 1e-3 ran for minutes.
    for speed in ["1e-30", "1e-9", "1e-3", "NaN", "1e9"] {
        sign(
            &["--text", "AB", "--speed", speed],
            &["--speed", "expected 0.1 to 10"],
        );
    }
    // In range, but the frames it would take are past the bound.
    sign(
        &[
            "--text",
            &"BERLIN ".repeat(40),
            "--speed",
            "0.1",
            "--hold",
            "10",
        ],
        &["frames at --speed 0.1", "more than the 30000"],
    );
    // 100 KB of text: refused at once, quoting a prefix only.
    let long = "A".repeat(100_000);
    let out = run(
        &dir,
        &[
            "sign", "--model", &model, "--avatar", &avatar, "--out", "x.gif", "--text", &long,
        ],
    );
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("100000 characters"), "{stderr}");
    assert!(
        stderr.len() < 400,
        "the error echoes the text: {} bytes",
        stderr.len()
    );
}

#[test]
fn bench_decode_bounds_its_frames() {
    let dir = scratch_with_checkpoint("hostile-bench");
    for (flag, v) in [
        ("--frames", "100000"),
        ("--frames", "1"),
        ("--warmup", "1000000000"),
    ] {
        fails(&dir, &["bench", "decode", flag, v], &[flag, "expected"]);
    }
}

#[test]
fn a_checkpoint_file_that_is_a_device_fifo_or_huge_is_refused() {
    let dir = scratch_with_checkpoint("hostile-ckpt-files");
    // config.json linked to the zero device read 2.1 GB before failing.
    std::fs::remove_file(dir.join("ckpt/config.json")).unwrap();
    std::os::unix::fs::symlink("/dev/zero", dir.join("ckpt/config.json")).unwrap();
    fails(&dir, &INFER_AB, &["config", "not a regular file"]);
    std::fs::remove_file(dir.join("ckpt/config.json")).unwrap();
    std::fs::write(dir.join("ckpt/config.json"), vec![b' '; 2 << 20]).unwrap();
    fails(&dir, &INFER_AB, &["config", "larger than"]);
    std::fs::copy(
        root().join("models/default/config.json"),
        dir.join("ckpt/config.json"),
    )
    .unwrap();
    // A FIFO as the weights blocked for ever.
    std::fs::remove_file(dir.join("ckpt/model.safetensors")).unwrap();
    mkfifo(&dir.join("ckpt/model.safetensors"));
    fails(&dir, &INFER_AB, &["not a regular file"]);
}

#[test]
fn huge_weights_fail_the_decode_instead_of_writing_nan_or_1e30() {
    use host_tools::model::checkpoint::{load_tensors, save_tensors};
    let dir = scratch_with_checkpoint("hostile-weights");
    let weights = dir.join("ckpt/model.safetensors");
    let mut tensors: Vec<_> = load_tensors(&weights, &candle_core::Device::Cpu)
        .unwrap()
        .into_iter()
        .collect();
    for (name, t) in tensors.iter_mut() {
        if name == "decoder.joint_out.weight" {
            *t = t.affine(1e30, 0.0).unwrap();
        }
    }
    save_tensors(&weights, &tensors).unwrap();
    fails(
        &dir,
        &INFER_AB,
        &["decoded frame 0, joint", "weights are broken"],
    );
}

#[test]
fn train_with_no_steps_is_refused_instead_of_reporting_a_checkpoint_it_never_wrote() {
    let dir = scratch_with_checkpoint("hostile-train");
    let config = bundled("configs/models/tiny.json");
    fails(
        &dir,
        &[
            "train", "--data", "none", "--config", &config, "--out", "run", "--steps", "0",
        ],
        &["--steps 0 trains nothing"],
    );
}

#[test]
fn a_clip_without_one_observed_joint_is_refused_unless_allowed() {
    let dir = scratch_with_checkpoint("hostile-static");
    // The fixture clip with every confidence zeroed: `pose convert` keeps the 50 joints as written.
    let mut pose = host_tools::pose::Pose::read(&dir.join("clip.pose")).unwrap();
    pose.confidence.iter_mut().for_each(|c| *c = 0.0);
    pose.write(&dir.join("blind.pose")).unwrap();
    let avatar = bundled("assets/avatar.stga");
    let render = [
        "render",
        "--pose",
        "blind.pose",
        "--avatar",
        &avatar,
        "--out",
        "x.gif",
    ];
    fails(&dir, &render, &["no joint is observed", "--allow-static"]);
    let mut allowed = render.to_vec();
    allowed.push("--allow-static");
    ok(&dir, &allowed);
}

#[test]
fn forward_refuses_a_batch_past_its_bounds_before_running_it() {
    use candle_core::{DType, Device, Tensor};
    let dir = scratch_with_checkpoint("hostile-forward");
    let dev = Device::Cpu;
    // T = 20,000 frames aborted in attention (T² per head).
    let batch = [
        ("tokens", Tensor::ones((1, 2), DType::U32, &dev).unwrap()),
        (
            "gloss_mask",
            Tensor::ones((1, 2), DType::F32, &dev).unwrap(),
        ),
        (
            "inputs",
            Tensor::zeros((1, 20_000, 50, 3), DType::F32, &dev).unwrap(),
        ),
    ]
    .map(|(n, t)| (n.to_string(), t));
    host_tools::model::checkpoint::save_tensors(&dir.join("batch.safetensors"), &batch).unwrap();
    fails(
        &dir,
        &[
            "forward",
            "--checkpoint",
            "ckpt",
            "--batch",
            "batch.safetensors",
            "--out",
            "o.safetensors",
        ],
        &["frames T is 20000, expected 1 to 2048"],
    );
}

/// Rewrites the tensor `name` of the scratch checkpoint `dir/ckpt` as `edit` makes it (every other
/// tensor as it was).
fn edit_checkpoint_tensor(
    dir: &Path,
    name: &str,
    edit: impl Fn(&candle_core::Tensor) -> candle_core::Result<candle_core::Tensor>,
) {
    use host_tools::model::checkpoint::{load_tensors, save_tensors};
    let weights = dir.join("ckpt/model.safetensors");
    let mut tensors: Vec<_> = load_tensors(&weights, &candle_core::Device::Cpu)
        .unwrap()
        .into_iter()
        .collect();
    let (_, t) = tensors
        .iter_mut()
        .find(|(n, _)| n == name)
        .unwrap_or_else(|| panic!("the checkpoint has no tensor {name}"));
    *t = edit(t).unwrap();
    save_tensors(&weights, &tensors).unwrap();
}

/// The first line of the error of a float decode that the frame check stops.
const FLOAT_FRAME_CHECK: [&str; 3] = [
    "the float decoder: decoded frame 0, joint",
    "beyond ±100 shoulder widths",
    "weights are broken",
];

/// `fails`, for commands that may warn before their error (`check` warns that the smoke corpus's
/// 25 fps is not the checkpoint's 12.5, `eval` notes that it resamples): a non-zero exit, only
/// `warning: ` and `note: ` lines before one last `error: ` line holding every one of `want`, and
/// no file added, removed or changed under `dir`. Returns stdout.
fn fails_after_warnings(dir: &Path, args: &[&str], want: &[&str]) -> String {
    let contents = |dir: &Path| -> Vec<(std::path::PathBuf, Option<Vec<u8>>)> {
        common::listing(dir)
            .into_iter()
            .map(|p| {
                let bytes = std::fs::read(dir.join(&p)).ok();
                (p, bytes)
            })
            .collect()
    };
    let before = contents(dir);
    let out = run(dir, args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{args:?} succeeded: {stderr}");
    assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    let lines: Vec<&str> = stderr.lines().collect();
    let (last, warnings) = lines.split_last().expect("an error");
    assert!(
        warnings
            .iter()
            .all(|l| l.starts_with("warning: ") || l.starts_with("note: ")),
        "{args:?}: {stderr}"
    );
    assert!(last.starts_with("error: "), "{args:?}: {stderr}");
    for w in want {
        assert!(last.contains(w), "{args:?}: {last:?} lacks {w:?}");
    }
    assert!(
        contents(dir) == before,
        "{args:?} left files behind, removed or changed some"
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// ×1e30 gloss embeddings (`encoder.embed.weight`): the frame check stops the decode at frame 0.
#[test]
fn huge_embeddings_fail_the_decode_instead_of_writing_nan_or_1e30() {
    let dir = scratch_with_checkpoint("hostile-embed");
    edit_checkpoint_tensor(&dir, "encoder.embed.weight", |t| t.affine(1e30, 0.0));
    fails(&dir, &INFER_AB, &FLOAT_FRAME_CHECK);
    assert!(!dir.join("x.pose").exists());
}

/// A finite 1e30 rest frame loads (the loader asks only for finite values), and is what the
/// decoder writes for the joints training never observed (7 to 28 here): the frame check stops
/// the decode at frame 0 instead.
#[test]
fn a_huge_rest_frame_fails_the_decode_instead_of_writing_1e30() {
    let dir = scratch_with_checkpoint("hostile-rest");
    edit_checkpoint_tensor(&dir, "buffers.rest_frame", |t| t.affine(0.0, 1e30));
    fails(&dir, &INFER_AB, &FLOAT_FRAME_CHECK);
    assert!(!dir.join("x.pose").exists());
}

/// `sign --float` decodes through the same `infer::decode`: the same check, and neither the GIF
/// nor the `--pose` output is written.
#[test]
fn sign_float_with_huge_weights_fails_the_decode_instead_of_drawing_1e30() {
    let dir = scratch_with_checkpoint("hostile-sign-float");
    edit_checkpoint_tensor(&dir, "decoder.joint_out.weight", |t| t.affine(1e30, 0.0));
    let avatar = bundled("assets/avatar.stga");
    fails(
        &dir,
        &[
            "sign", "--text", "AB", "--float", "ckpt", "--avatar", &avatar, "--out", "x.gif",
            "--pose", "x.pose",
        ],
        &FLOAT_FRAME_CHECK,
    );
    assert!(!dir.join("x.gif").exists() && !dir.join("x.pose").exists());
}

/// `eval` reported a DTW-MJE of 8.9e29 for such a checkpoint; now it fails, naming the checkpoint
/// and the frame, and prints no score.
#[test]
fn eval_of_huge_weights_fails_instead_of_reporting_a_1e29_error() {
    let dir = scratch_with_checkpoint("hostile-eval-weights");
    common::smoke_corpus_in(&dir, "data");
    edit_checkpoint_tensor(&dir, "decoder.joint_out.weight", |t| t.affine(1e30, 0.0));
    let stdout = fails_after_warnings(
        &dir,
        &[
            "eval",
            "--data",
            "data",
            "--checkpoint",
            "ckpt",
            "--max-frames",
            "10",
        ],
        &[
            "checkpoint ckpt: predicting sample",
            "the float decoder: decoded frame 0, joint",
            "weights are broken",
        ],
    );
    assert!(!stdout.contains("float checkpoint"), "a score: {stdout}");
}

/// `convert-weights` on huge but finite weights, end to end: a 1e30 norm gain (its product's
/// input) and a 1e30 output layer (what the free-running calibration feeds back into
/// `decoder.frame_in`) are each refused, naming the product, and no model file is written.
#[test]
fn convert_weights_refuses_huge_weights_and_writes_no_model() {
    for (tensor, product) in [
        (
            "encoder.layers.0.norm1.weight",
            "encoder.layers.0.ffn.fc1.weight",
        ),
        ("decoder.joint_out.weight", "decoder.frame_in.weight"),
    ] {
        let dir = scratch_with_checkpoint("hostile-convert-weights");
        common::smoke_corpus_in(&dir, "data");
        edit_checkpoint_tensor(&dir, tensor, |t| t.affine(1e30, 0.0));
        fails(
            &dir,
            &[
                "convert-weights",
                "--checkpoint",
                "ckpt",
                "--calibration",
                "data",
                "--out",
                "m.stgt",
            ],
            &[
                &format!("the calibrated input of {product} reaches |x| = "),
                "e30, beyond 1e6: the float model's weights overflow",
            ],
        );
        assert!(!dir.join("m.stgt").exists(), "{tensor}");
    }
}

/// The bundled int8 model with one tensor changed as `edit` changes it, re-sealed (correct CRC)
/// as `dir/m.stgt`.
fn edited_int8_model(dir: &Path, name: &str, edit: impl Fn(&mut stgt_weights::model::TensorData)) {
    use stgt_weights::model::{ModelFile, ModelView};
    let bytes = std::fs::read(root().join("models/default.stgt")).unwrap();
    let mut file = ModelFile::from_view(&ModelView::parse(&bytes).unwrap());
    // Re-sealing alone changes nothing: the edit is what each command below objects to.
    assert!(file.to_bytes().unwrap() == bytes);
    let t = file
        .tensors
        .iter_mut()
        .find(|t| t.name == name)
        .unwrap_or_else(|| panic!("the model has no tensor {name}"));
    edit(t);
    std::fs::write(dir.join("m.stgt"), file.to_bytes().unwrap()).unwrap();
}

/// The int8 decode (`device::decode_to_end`) is frame-checked as the float one is: a rest frame of
/// 1000 (unobserved joints are written as the rest frame) or ×1e6 dequantisation scales of the
/// output layer fail `sign --model` and `check`, naming the frame, and write nothing.
#[test]
fn an_int8_model_decoding_past_100_fails_naming_the_frame() {
    let dir = scratch_with_checkpoint("hostile-int8-frames");
    common::smoke_corpus_in(&dir, "data");
    let avatar = bundled("assets/avatar.stga");
    let sign = [
        "sign", "--text", "AB", "--model", "m.stgt", "--avatar", &avatar, "--out", "x.gif",
        "--pose", "x.pose",
    ];
    let check = [
        "check",
        "--model",
        "m.stgt",
        "--checkpoint",
        "ckpt",
        "--data",
        "data",
    ];
    edited_int8_model(&dir, "buffers.rest_frame", |t| {
        t.data = t
            .data
            .chunks_exact(4)
            .flat_map(|_| 1000f32.to_le_bytes())
            .collect();
    });
    let rest = [
        "the int8 decoder: decoded frame 0, joint 7 has the coordinate 1000: beyond ±100 \
         shoulder widths, so the model's weights are broken",
    ];
    fails(&dir, &sign, &rest);
    fails_after_warnings(&dir, &check, &rest);
    edited_int8_model(&dir, "decoder.joint_out.weight", |t| {
        t.scales.iter_mut().for_each(|s| *s *= 1e6);
    });
    let scaled = [
        "the int8 decoder: decoded frame 0, joint 0 has the coordinate",
        "beyond ±100 shoulder widths, so the model's weights are broken",
    ];
    fails(&dir, &sign, &scaled);
    fails_after_warnings(&dir, &check, &scaled);
    assert!(!dir.join("x.gif").exists() && !dir.join("x.pose").exists());
}
