#!/usr/bin/env python3
"""Issue 12 item 4, the ablation of the paper's Tables 1-2 (stgt-paper.md): the five decoder
variants, and graph `c` against `c+m` for the full model, each trained with 3 seeds on the same data
and the same step budget, then scored on the unseen test words.

From train/ (or anywhere with the package installed):

    python3 -m stgt_train.experiments.ablation          # train what is not done, score, print the table
    python3 -m stgt_train.experiments.ablation --train  # only train (resumes a run cut off midway;
                                                        # one copy per free core, they share the runs)
    python3 -m stgt_train.experiments.ablation --table  # only the table, from docs/runs/ablation/*/
                                                        # result.json, into docs/runs/ablation/table.md
                                                        # and docs/RESULTS.md

Every run is `configs/experiments/ablation.json` with its variant and graph replaced, trained by the
PyTorch trainer on one thread (`nice -n 10`) into runs/ablation/<variant>[-c]-s<seed>/ (scratch,
ignored by git: weights, resumable state, logs). A scored run's small results (result.json, its
config.json, meta.json, loss.png and training log) are kept in docs/runs/ablation/, with
references.json and table.md; a run whose result.json is there is not trained again. The budget is what
one CPU core allows for 18 runs over a few sittings: d 16, 3,000 steps of batch 8 (the bundled
joint-token model is d 32 and 7,500 steps of batch 16; 1,000 steps of batch 8 left every variant
worse than the mean pose, LER 0.96-0.98), so the table compares the variants at an equal, small
budget. Runs go seed by seed, so a cut-off experiment holds every variant with the seeds done so
far, and a cut-off run resumes where it stopped.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
from pathlib import Path

from stgt_train.experiments import repo_root

ROOT = repo_root()
DATA = ROOT / "data" / "gsg-12.5"
BASE = ROOT / "configs" / "experiments" / "ablation.json"
#: Run state: weights, resumable state, snapshots, logs, locks (runs/ is not committed).
OUT = ROOT / "runs" / "ablation"
#: What is committed of the runs: per-run results, references.json, table.md (docs/runs/README.md).
KEEP = ROOT / "docs" / "runs" / "ablation"
#: One binary for the whole experiment ($STGT_HOST_TOOLS: a pinned copy, so a rebuild of the
#: working tree while it runs cannot change how later runs are scored).
HOST = Path(os.environ.get("STGT_HOST_TOOLS", ROOT / "target" / "release" / "host-tools")).resolve()
SEEDS = (1, 2, 3)
#: name -> (variant, graph), in the order of the paper's Table 1, then its Table 2's graph row.
VARIANTS = {
    "pt": ("pt", "c+m"),
    "s-gsa+gcn": ("s-gsa+gcn", "c+m"),
    "gcn+t-gsa": ("gcn+t-gsa", "c+m"),
    "st-gsa": ("st-gsa", "c+m"),
    "st-gsa+gcn": ("st-gsa+gcn", "c+m"),
    "st-gsa+gcn, graph c": ("st-gsa+gcn", "c"),
}
ENV = {**os.environ, "RAYON_NUM_THREADS": "1", "PYTHONPATH": str(ROOT / "train")}
JITTER = ROOT / "data" / "gsg-12.5-jitter"
JITTER_ARGS = ["--speed-jitter", "0.2", "--scale-jitter", "0.1"]
#: The bundled models beside the references (`host-tools eval` rows: float, then int8).
BUNDLED = ["--checkpoint", ROOT / "models" / "default", "--checkpoint", ROOT / "models" / "stgt",
           "--model", ROOT / "models" / "default.stgt", "--model", ROOT / "models" / "stgt.stgt"]
METRICS = ("dtw_mje", "length_error", "ler", "bleu1", "bleu2", "bleu3", "bleu4", "rouge_l")
#: stgt-paper.md Table 2 (RWTH-PHOENIX-Weather-2014T, back-translated words; BLEU-1..4, ROUGE),
#: and Table 1's graph rows (measured on the S-GSA & GCN decoder: BLEU-1, ROUGE).
PAPER = {
    "pt": (32.25, 20.35, 14.59, 11.38, 33.09),
    "s-gsa+gcn": (34.35, 23.20, 17.25, 13.87, 36.24),
    "gcn+t-gsa": (32.92, 21.20, 15.50, 12.21, 33.47),
    "st-gsa": (35.09, 23.94, 18.07, 14.52, 37.01),
    "st-gsa+gcn": (36.01, 24.33, 18.69, 15.17, 37.62),
}
PAPER_GRAPH = {"c": (33.52, 35.39), "c+m": (34.35, 36.24)}
#: The paper's orderings (better, worse, what it reports), each checked here on BLEU-1.
ORDERINGS = [
    ("s-gsa+gcn", "pt", "S-GSA & GCN over the Transformer: +2.10 BLEU-1"),
    ("gcn+t-gsa", "pt", "GCN & T-GSA over the Transformer: +0.67 BLEU-1"),
    ("st-gsa", "pt", "ST-GSA over the Transformer: +2.84 BLEU-1"),
    ("st-gsa", "s-gsa+gcn", "ST-GSA over S-GSA & GCN: +0.74 BLEU-1"),
    ("st-gsa+gcn", "st-gsa", "the gated GCN over ST-GSA alone: +0.92 BLEU-1"),
    ("st-gsa+gcn", "st-gsa+gcn, graph c", "graph C & M over C: +0.83 BLEU-1 (Table 1, on S-GSA & GCN)"),
]


def run_dir(name: str, seed: int) -> Path:
    variant, graph = VARIANTS[name]
    suffix = "" if graph == "c+m" else "-" + graph
    return OUT / f"{variant}{suffix}-s{seed}"


def config_for(name: str) -> Path:
    """The base config with this row's variant and graph, written beside the runs."""
    variant, graph = VARIANTS[name]
    cfg = json.loads(BASE.read_text())
    cfg["model"].update(variant=variant, graph=graph)
    path = OUT / "configs" / (run_dir(name, 0).name.removesuffix("-s0") + ".json")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(cfg, indent=2) + "\n")
    return path


def trained(run: Path) -> bool:
    steps = json.loads(BASE.read_text())["train"]["steps"]
    state = run / "state.json"
    return state.exists() and json.loads(state.read_text())["step"] >= steps


def claim(run: Path) -> Path | None:
    """The run's lock file, created for this process; None while another live process holds it
    (so several copies of this script, one per core, share the runs)."""
    lock = OUT / f"{run.name}.lock"
    try:
        fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        try:
            pid = int(lock.read_text())
            if pid <= 0:
                raise ValueError(pid)
            os.kill(pid, 0)
            return None
        except (ProcessLookupError, ValueError):
            lock.unlink(missing_ok=True)  # its process is gone
            return claim(run)
    os.write(fd, str(os.getpid()).encode())
    os.close(fd)
    return lock


def kept(run: Path) -> Path:
    """The run's committed folder (docs/runs/ablation/<run>/)."""
    return KEEP / run.name


def keep(run: Path) -> None:
    """Copies a finished run's small files beside its result: config.json, meta.json, loss.png and
    its training log (the weights and the resumable state stay in runs/)."""
    kept(run).mkdir(parents=True, exist_ok=True)
    for name in ("config.json", "meta.json", "loss.png"):
        if (run / name).exists():
            shutil.copyfile(run / name, kept(run) / name)
    log = OUT / f"{run.name}.log"
    if log.exists():
        shutil.copyfile(log, KEEP / log.name)
    config = OUT / "configs" / (run.name.rsplit("-s", 1)[0] + ".json")
    if config.exists():
        (KEEP / "configs").mkdir(parents=True, exist_ok=True)
        shutil.copyfile(config, KEEP / "configs" / config.name)


def train(name: str, seed: int) -> None:
    run = run_dir(name, seed)
    if trained(run) or (kept(run) / "result.json").exists():
        return
    lock = claim(run)
    if lock is None:
        return
    try:
        if trained(run):  # finished by another copy meanwhile
            return
        resume = ["--resume"] if (run / "last.safetensors").exists() else []
        print(f"+ train {run.name}", file=sys.stderr, flush=True)
        with open(OUT / f"{run.name}.log", "a") as log:
            subprocess.run(
                ["nice", "-n", "10", sys.executable, "-m", "stgt_train", "--data", DATA, "--config",
                 config_for(name), "--out", run, "--host-tools", HOST, "--threads", "1", "--seed", str(seed),
                 "--no-progress", *resume],
                cwd=ROOT / "train", env=ENV, stdout=log, stderr=subprocess.STDOUT, check=True,
            )
    finally:
        lock.unlink(missing_ok=True)


def evaluate(data: Path, models: list) -> list:
    """The rows of `host-tools eval --backtranslate --json` on the test words of `data`."""
    cmd = ["nice", "-n", "10", HOST, "eval", "--data", data, "--backtranslate", "--json", *models]
    print("+", " ".join(map(str, cmd[3:])), file=sys.stderr, flush=True)
    r = subprocess.run(list(map(str, cmd)), env=ENV, text=True, capture_output=True)
    if r.returncode != 0:
        sys.exit(f"host-tools eval failed:\n{r.stderr}")
    return [{k: row[k] for k in ("method", "n", *METRICS)} for row in json.loads(r.stdout)["results"]]


def references() -> dict:
    path = KEEP / "references.json"
    if path.exists():
        return json.loads(path.read_text())
    if not (JITTER / "manifest.json").exists():
        recipe = json.loads((DATA / "manifest.json").read_text())["recipe"]
        subprocess.run(list(map(str, [HOST, "data", "build", "--language", recipe["language"], "--words",
                                      ROOT / recipe["words"], "--fps", recipe["fps"], "--seed", recipe["seed"],
                                      *JITTER_ARGS, "--out", JITTER])), check=True, env=ENV)
    refs = {"exact": evaluate(DATA, BUNDLED), "jitter": evaluate(JITTER, BUNDLED)}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(refs, indent=1) + "\n")
    return refs


def score(name: str, seed: int) -> dict | None:
    run = run_dir(name, seed)
    path = kept(run) / "result.json"
    if path.exists():
        return json.loads(path.read_text())
    if not trained(run):
        return None
    rows = evaluate(DATA, ["--checkpoint", run])
    state = json.loads((run / "state.json").read_text())
    result = {"run": run.name, "variant": name, "seed": seed, "steps": state["step"],
              "train_seconds": state["seconds"], **rows[-1]}
    keep(run)
    path.write_text(json.dumps(result, indent=1) + "\n")
    return result


def mean_sd(values: list) -> tuple:
    return statistics.mean(values), (statistics.stdev(values) if len(values) > 1 else float("nan"))


def fmt(values: list, digits: int) -> str:
    m, sd = mean_sd(values)
    return f"{m:.{digits}f}" if len(values) == 1 else f"{m:.{digits}f} ± {sd:.{digits}f}"


def reference_table(refs: dict) -> list:
    lines = ["| reference or model | corpus | DTW-MJE | length error (frames) | LER | BLEU-1 | BLEU-2 | BLEU-3 | "
             "BLEU-4 | ROUGE-L |", "|---|---|---|---|---|---|---|---|---|---|"]
    for corpus, label in (("exact", "gsg-12.5"), ("jitter", "gsg-12.5-jitter")):
        for r in refs[corpus]:
            lines.append(f"| {r['method']} | {label} | {r['dtw_mje']:.4f} | {r['length_error']:.2f} | {r['ler']:.3f} | "
                         + " | ".join(f"{r[k]:.3f}" for k in ("bleu1", "bleu2", "bleu3", "bleu4", "rouge_l")) + " |")
    return lines


def ablation_table(results: dict, refs: dict) -> list:
    lines = ["| decoder | graph | seeds | DTW-MJE | LER | BLEU-1 | BLEU-2 | BLEU-3 | BLEU-4 | ROUGE-L | "
             "paper BLEU-1 / BLEU-4 / ROUGE |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in refs["exact"]:
        if r["method"] in ("ground truth", "clip stitching"):
            lines.append(f"| *{r['method']}* | | | {r['dtw_mje']:.4f} | {r['ler']:.3f} | "
                         + " | ".join(f"{r[k]:.3f}" for k in ("bleu1", "bleu2", "bleu3", "bleu4", "rouge_l"))
                         + " | |")
    for name, (variant, graph) in VARIANTS.items():
        rs = results[name]
        if graph == "c":
            paper = f"({PAPER_GRAPH['c'][0]:.2f} / – / {PAPER_GRAPH['c'][1]:.2f}, S-GSA & GCN)"
        else:
            b1, _, _, b4, rouge = PAPER[variant]
            paper = f"{b1:.2f} / {b4:.2f} / {rouge:.2f}"
        if not rs:
            lines.append(f"| {variant} | {graph} | 0 | not run yet | | | | | | | {paper} |")
            continue
        cells = [fmt([r["dtw_mje"] for r in rs], 4), fmt([r["ler"] for r in rs], 3)]
        cells += [fmt([r[k] for r in rs], 3) for k in ("bleu1", "bleu2", "bleu3", "bleu4", "rouge_l")]
        lines.append(f"| {variant} | {graph} | {len(rs)} | " + " | ".join(cells) + f" | {paper} |")
    return lines


def verdict(better: list, worse: list, higher_is_better: bool, digits: int) -> str:
    """Whether `better` beats `worse` on the mean by more than the larger seed standard deviation."""
    (ma, sa), (mb, sb) = mean_sd(better), mean_sd(worse)
    gain = (ma - mb) if higher_is_better else (mb - ma)
    spread = max(sa, sb)
    word = ("holds" if gain > spread else "reversed" if -gain > spread
            else "not resolved (within one seed s.d.)")
    return f"{ma:.{digits}f} vs {mb:.{digits}f}, s.d. up to {spread:.{digits}f}: {word}"


def orderings(results: dict) -> list:
    """Each of the paper's orderings, here on mean BLEU-1 (the paper's measure) and DTW-MJE."""
    out = []
    for better, worse, claim in ORDERINGS:
        a, b = results[better], results[worse]
        if len(a) < 2 or len(b) < 2:
            out.append(f"- {claim}: not yet measured (seeds: {len(a)} and {len(b)}; 2 each are needed).")
            continue
        bleu = verdict([r["bleu1"] for r in a], [r["bleu1"] for r in b], True, 3)
        mje = verdict([r["dtw_mje"] for r in a], [r["dtw_mje"] for r in b], False, 4)
        out.append(f"- {claim}: BLEU-1 {bleu}; DTW-MJE {mje}.")
    return out


def plot(results: dict, refs: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [n for n in VARIANTS if results[n]]
    if not names:
        return
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for ax, key, label in ((axes[0], "bleu1", "BLEU-1 of the recogniser's reading (higher is better)"),
                           (axes[1], "dtw_mje", "DTW-MJE, shoulder widths (lower is better)")):
        for i, n in enumerate(names):
            vals = [r[key] for r in results[n]]
            ax.scatter([i] * len(vals), vals, color="tab:blue", s=18, zorder=3)
            ax.hlines(statistics.mean(vals), i - 0.3, i + 0.3, color="black")
        for r, style in zip((r for r in refs["exact"] if r["method"] in ("mean pose", "nearest training word")),
                            (":", "--")):
            ax.axhline(r[key], color="gray", linestyle=style, linewidth=1, label=r["method"])
        ax.legend(fontsize=7, loc="best")
        ax.set_xticks(range(len(names)), [n.replace(", graph ", "\ngraph ") for n in names], fontsize=8, rotation=20)
        ax.set_title(label, fontsize=9)
        ax.grid(axis="y", alpha=0.3)
    steps = json.loads(BASE.read_text())["train"]
    fig.suptitle(f"Decoder ablation on data/gsg-12.5 test words: d 16, {steps['steps']:,} steps of batch "
                 f"{steps['batch']}, one dot per seed, bar = mean", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


RESULTS = ROOT / "docs" / "RESULTS.md"
BEGIN = "<!-- ablation.py --table writes from here -->"
END = "<!-- to here -->"


def fill_results(lines: list) -> None:
    """Replaces what lies between the markers in docs/RESULTS.md with `lines` (the file is left
    as it was if either marker is missing)."""
    text = RESULTS.read_text()
    head, sep, rest = text.partition(BEGIN)
    _, sep2, tail = rest.partition(END)
    if not (sep and sep2):
        print(f"warning: {RESULTS} has no {BEGIN!r} ... {END!r}: not updated", file=sys.stderr)
        return
    RESULTS.write_text(head + BEGIN + "\n" + "\n".join(lines) + "\n" + END + tail)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--train", action="store_true", help="only train the runs not yet done")
    p.add_argument("--table", action="store_true", help="only score what is trained and write the tables and the plot")
    a = p.parse_args()
    OUT.mkdir(parents=True, exist_ok=True)
    if not a.table:
        for seed in SEEDS:
            for name in VARIANTS:
                train(name, seed)
                if not a.train:
                    score(name, seed)
    if a.train:
        return 0
    refs = references()
    results = {n: [r for s in SEEDS if (r := score(n, s)) is not None] for n in VARIANTS}
    ablation = [*ablation_table(results, refs), "", *orderings(results)]
    text = "\n".join(["### References", "", *reference_table(refs), "", "### Decoder ablation", "",
                      *ablation, ""])
    KEEP.mkdir(parents=True, exist_ok=True)
    (KEEP / "table.md").write_text(text)
    done = sum(len(rs) for rs in results.values())
    fill_results([f"Runs done: **{done} of {len(VARIANTS) * len(SEEDS)}**.", "", *ablation])
    plot(results, refs, ROOT / "docs" / "img" / "ablation.png")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
