//! `host-tools`: the operator's command line. The commands and the dispatch into them; each is
//! in [`host_tools::cmd`].

use clap::{Parser, Subcommand};
use host_tools::cmd;

/// Host tools for STGT sign-language production on signage devices.
#[derive(Debug, Parser)]
#[command(name = "host-tools", version, about, long_about = None)]
#[cfg_attr(
    not(feature = "float"),
    command(
        after_help = "This is the lean build (sign, render, data, avatar, files): the float \
        model's commands (train, infer, eval, forward, convert-weights, check, schema, bench) need \
        `cargo build --release -p host-tools --features float`."
    )
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Skeleton graph: joints, edge sets and Laplacians (paper §III-A).
    Graph(cmd::graph::Args),
    /// Read, inspect and convert pose-format `.pose` files.
    #[command(subcommand)]
    Pose(cmd::pose::Command),
    /// Fetch real recordings and build training sets.
    #[command(subcommand)]
    Data(cmd::data::Command),
    #[cfg(feature = "float")]
    /// Train the float STGT model.
    Train(cmd::train::Args),
    #[cfg(feature = "float")]
    /// Decode glosses to a 50-joint `.pose` with a float checkpoint.
    Infer(cmd::infer::Args),
    #[cfg(feature = "float")]
    /// Score checkpoints, int8 models, references and baselines on a data split (DTW-MJE, length
    /// error; with --backtranslate letter error rate, BLEU, ROUGE-L).
    Eval(cmd::eval::Args),
    #[cfg(feature = "float")]
    /// Teacher-forced outputs of a float checkpoint on a batch file (compares trainers).
    Forward(cmd::forward::Args),
    #[cfg(feature = "float")]
    /// Convert a float checkpoint into the int8 device model file (calibrates activation scales).
    ConvertWeights(cmd::convert_weights::Args),
    /// Convert the MakeHuman avatar into the device avatar file.
    ImportAvatar(cmd::import_avatar::Args),
    /// Bake the caption font (bitmap glyphs for every letter of the models) from a TrueType font.
    ImportFont(cmd::import_font::Args),
    /// Sign text: fingerspell it with the int8 device model and draw the avatar (GIF, .pose, PNG).
    Sign(cmd::sign::Args),
    /// Render a `.pose` as skeleton and skinned avatar to GIF/PNG.
    Render(cmd::render::Args),
    #[cfg(feature = "float")]
    /// Check the int8 model file against its float checkpoint (teacher-forced and free-running).
    Check(cmd::check::Args),
    /// The network's tensors for a config (name, dtype, shape), or its variant tables: what the
    /// PyTorch trainer and the scripts read instead of keeping their own.
    #[cfg(feature = "float")]
    Schema(cmd::schema::Args),
    /// Make an Ed25519 key pair for signing model and avatar files (OUT.key secret, OUT.pub).
    Keygen(cmd::seal::KeygenArgs),
    /// Sign a model or avatar file with a content version, for devices that trust the key.
    Seal(cmd::seal::SealArgs),
    /// Say whether a device trusting a key would load each file (signature, key, version).
    Verify(cmd::seal::VerifyArgs),
    #[cfg(feature = "float")]
    /// Benchmarks (decode, skin).
    #[command(subcommand)]
    Bench(cmd::bench::Command),
    /// A command of the float build (train, infer, eval, forward, convert-weights, check, schema, bench),
    /// which this lean build leaves out.
    #[cfg(not(feature = "float"))]
    #[command(external_subcommand)]
    Float(Vec<String>),
}

/// The commands that need candle's float model, built only with the `float` feature.
#[cfg(not(feature = "float"))]
const FLOAT_COMMANDS: [&str; 8] = [
    "train",
    "infer",
    "eval",
    "forward",
    "convert-weights",
    "check",
    "schema",
    "bench",
];

/// What a lean build answers for a command it does not have.
#[cfg(not(feature = "float"))]
fn lean_build_refusal(command: &str) -> anyhow::Error {
    if FLOAT_COMMANDS.contains(&command) {
        anyhow::anyhow!(
            "`{command}` needs the float model (candle), which this build leaves out: build \
             host-tools with `cargo build --release -p host-tools --features float` (or run \
             `cargo run --release -p host-tools --features float -- {command} …`)"
        )
    } else {
        anyhow::anyhow!("unknown command `{command}`; `host-tools --help` lists them")
    }
}

fn main() {
    let cli = Cli::parse();
    if let Err(e) = host_tools::output::remove_partials_on_signal() {
        eprintln!("warning: {e:#}; an interrupted run may leave hidden .partial files");
    }
    let result = match cli.command {
        Command::Graph(a) => cmd::graph::run(a),
        Command::Pose(c) => cmd::pose::run(c),
        Command::Data(c) => cmd::data::run(c),
        #[cfg(feature = "float")]
        Command::Train(a) => cmd::train::run(a),
        #[cfg(feature = "float")]
        Command::Infer(a) => cmd::infer::run(a),
        #[cfg(feature = "float")]
        Command::Eval(a) => cmd::eval::run(a),
        #[cfg(feature = "float")]
        Command::Forward(a) => cmd::forward::run(a),
        #[cfg(feature = "float")]
        Command::ConvertWeights(a) => cmd::convert_weights::run(a),
        Command::ImportAvatar(a) => cmd::import_avatar::run(a),
        Command::ImportFont(a) => cmd::import_font::run(a),
        Command::Sign(a) => cmd::sign::run(a),
        Command::Render(a) => cmd::render::run(a),
        #[cfg(feature = "float")]
        Command::Check(a) => cmd::check::run(a),
        #[cfg(feature = "float")]
        Command::Schema(a) => cmd::schema::run(a),
        Command::Keygen(a) => cmd::seal::keygen(a),
        Command::Seal(a) => cmd::seal::seal(a),
        Command::Verify(a) => cmd::seal::verify(a),
        #[cfg(feature = "float")]
        Command::Bench(c) => cmd::bench::run(c),
        #[cfg(not(feature = "float"))]
        Command::Float(words) => Err(lean_build_refusal(&words[0])),
    };
    if let Err(e) = result {
        // One clear line for the operator: the chain of contexts, no backtrace.
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
