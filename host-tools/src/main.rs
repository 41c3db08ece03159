//! `host-tools`: the operator's command line. Argument parsing only; the work is in the library.

use clap::{Parser, Subcommand};

/// Host tools for STGT sign-language production on signage devices.
#[derive(Debug, Parser)]
#[command(name = "host-tools", version, about, long_about = None)]
#[cfg_attr(
    not(feature = "float"),
    command(
        after_help = "This is the lean build (sign, render, data, avatar, files): the float \
        model's commands (train, infer, eval, forward, convert-weights, check, bench) need \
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
    Graph(host_tools::graph_stats::Args),
    /// Read, inspect and convert pose-format `.pose` files.
    #[command(subcommand)]
    Pose(host_tools::pose::Command),
    /// Fetch real recordings and build training sets.
    #[command(subcommand)]
    Data(host_tools::data::Command),
    #[cfg(feature = "float")]
    /// Train the float STGT model.
    Train(host_tools::train::Args),
    #[cfg(feature = "float")]
    /// Decode glosses to a 50-joint `.pose` with a float checkpoint.
    Infer(host_tools::infer::Args),
    #[cfg(feature = "float")]
    /// Score checkpoints, int8 models, references and baselines on a data split (DTW-MJE, length
    /// error; with --backtranslate letter error rate, BLEU, ROUGE-L).
    Eval(host_tools::eval::Args),
    #[cfg(feature = "float")]
    /// Teacher-forced outputs of a float checkpoint on a batch file (compares trainers).
    Forward(host_tools::forward::Args),
    #[cfg(feature = "float")]
    /// Convert a float checkpoint into the int8 device model file (calibrates activation scales).
    ConvertWeights(host_tools::convert::Args),
    /// Convert the MakeHuman avatar into the device avatar file.
    ImportAvatar(host_tools::avatar::Args),
    /// Sign text: fingerspell it with the int8 device model and draw the avatar (GIF, .pose, PNG).
    Sign(host_tools::sign::Args),
    /// Render a `.pose` as skeleton and skinned avatar to GIF/PNG.
    Render(host_tools::render::Args),
    #[cfg(feature = "float")]
    /// Check the int8 model file against its float checkpoint (teacher-forced and free-running).
    Check(host_tools::check::Args),
    /// Make an Ed25519 key pair for signing model and avatar files (OUT.key secret, OUT.pub).
    Keygen(host_tools::seal::KeygenArgs),
    /// Sign a model or avatar file with a content version, for devices that trust the key.
    Seal(host_tools::seal::SealArgs),
    /// Say whether a device trusting a key would load each file (signature, key, version).
    Verify(host_tools::seal::VerifyArgs),
    #[cfg(feature = "float")]
    /// Benchmarks (decode, skin).
    #[command(subcommand)]
    Bench(host_tools::bench::Command),
    /// A command of the float build (train, infer, eval, forward, convert-weights, check, bench),
    /// which this lean build leaves out.
    #[cfg(not(feature = "float"))]
    #[command(external_subcommand)]
    Float(Vec<String>),
}

/// The commands that need candle's float model, built only with the `float` feature.
#[cfg(not(feature = "float"))]
const FLOAT_COMMANDS: [&str; 7] = [
    "train",
    "infer",
    "eval",
    "forward",
    "convert-weights",
    "check",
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
        Command::Graph(a) => host_tools::graph_stats::run(a),
        Command::Pose(c) => host_tools::pose::run(c),
        Command::Data(c) => host_tools::data::run(c),
        #[cfg(feature = "float")]
        Command::Train(a) => host_tools::train::run(a),
        #[cfg(feature = "float")]
        Command::Infer(a) => host_tools::infer::run(a),
        #[cfg(feature = "float")]
        Command::Eval(a) => host_tools::eval::run(a),
        #[cfg(feature = "float")]
        Command::Forward(a) => host_tools::forward::run(a),
        #[cfg(feature = "float")]
        Command::ConvertWeights(a) => host_tools::convert::run(a),
        Command::ImportAvatar(a) => host_tools::avatar::run(a),
        Command::Sign(a) => host_tools::sign::run(a),
        Command::Render(a) => host_tools::render::run(a),
        #[cfg(feature = "float")]
        Command::Check(a) => host_tools::check::run(a),
        Command::Keygen(a) => host_tools::seal::keygen(a),
        Command::Seal(a) => host_tools::seal::seal(a),
        Command::Verify(a) => host_tools::seal::verify(a),
        #[cfg(feature = "float")]
        Command::Bench(c) => host_tools::bench::run(c),
        #[cfg(not(feature = "float"))]
        Command::Float(words) => Err(lean_build_refusal(&words[0])),
    };
    if let Err(e) = result {
        // One clear line for the operator: the chain of contexts, no backtrace.
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
