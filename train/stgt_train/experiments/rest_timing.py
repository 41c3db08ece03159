#!/usr/bin/env python3
"""Measures, on the lexicon's real clips, what `host-tools/src/rest.rs` takes from them:

- how long the signing wrist takes to rise from the clip's start to its signing height, and to
  fall back at the end (RISE_SECONDS, FALL_SECONDS: the medians over every clip);
- which hands sign each language's letters (LEXICON_HANDS): a hand signs in a clip when it is
  tracked in most frames and its wrist rises above the lower chest (one shoulder width below the
  shoulders).

Run after `host-tools data fetch` and `cargo build --release -p host-tools`, from train/ (or
anywhere with the package installed; the defaults are the checkout's):
    python3 -m stgt_train.experiments.rest_timing [--host-tools PATH] [--lexicon DIR]
"""
import argparse, collections, glob, json, os, statistics, subprocess, tempfile

from stgt_train.experiments import repo_root

ROOT = repo_root()

# MediaPipe Holistic as the lexicon stores it: 33 pose points, 478 face, 21 left hand, 21 right.
POINTS = 586
L_SHOULDER, R_SHOULDER, L_WRIST, R_WRIST = 11, 12, 15, 16
L_HAND, R_HAND = 33 + 478, 33 + 478 + 21


def clip(host_tools, path, scratch):
    subprocess.run([host_tools, "pose", "info", path, "--dump-json", scratch], check=True, capture_output=True)
    j = json.load(open(scratch))
    d, c, T = j["data"], j["confidence"], j["frames"]
    xy = lambda t, k: (d[3 * (t * POINTS + k)], d[3 * (t * POINTS + k) + 1])
    seen = lambda t, k, at=0.5: c[t * POINTS + k] > at
    return j["fps"], T, xy, seen


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--host-tools", default=str(ROOT / "target/release/host-tools"))
    ap.add_argument("--lexicon", default=str(ROOT / "data/raw/fingerspelling_lexicon"))
    a = ap.parse_args()
    rise, fall = [], []
    hands = collections.defaultdict(collections.Counter)
    with tempfile.TemporaryDirectory() as tmp:
        scratch = os.path.join(tmp, "clip.json")
        for path in sorted(glob.glob(os.path.join(a.lexicon, "*", "*.pose"))):
            lang = os.path.basename(os.path.dirname(path))
            fps, T, xy, seen = clip(a.host_tools, path, scratch)
            # Height of each wrist above the shoulders' midpoint, in shoulder widths (y down).
            def heights(w):
                out = []
                for t in range(T):
                    if seen(t, w) and seen(t, L_SHOULDER) and seen(t, R_SHOULDER):
                        (lx, ly), (rx, ry) = xy(t, L_SHOULDER), xy(t, R_SHOULDER)
                        out.append((t, (xy(t, w)[1] - (ly + ry) / 2) / max(abs(lx - rx), 1e-6)))
                return out
            signing = ""
            for side, wrist, hand in (("L", L_WRIST, L_HAND), ("R", R_WRIST, R_HAND)):
                tracked = sum(seen(t, hand, 0.0) for t in range(T)) / T
                h = heights(wrist)
                if tracked > 0.5 and h and min(v for _, v in h) < 1.0:
                    signing += side
            hands[lang][signing or "-"] += 1
            # Rise and fall of the wrist that travels furthest up and down.
            best = max((heights(w) for w in (L_WRIST, R_WRIST)), key=lambda h: (max(v for _, v in h) - min(v for _, v in h)) if len(h) >= T // 2 else -1)
            if len(best) < T // 2:
                continue
            top, bottom = min(v for _, v in best), max(v for _, v in best)
            if bottom - top < 0.1:
                continue
            near = [t for t, v in best if v - top < 0.1 * (bottom - top)]
            rise.append(near[0] / fps)
            fall.append((T - 1 - near[-1]) / fps)
    q = lambda v: ", ".join(f"{x:.2f}" for x in statistics.quantiles(v, n=4))
    print(f"{len(rise)} clips: rise median {statistics.median(rise):.2f} s (quartiles {q(rise)}), "
          f"fall median {statistics.median(fall):.2f} s (quartiles {q(fall)})")
    for lang, n in sorted(hands.items()):
        print(f"{lang}: clips signed with " + ", ".join(f"{k} {v}" for k, v in sorted(n.items())))


if __name__ == "__main__":
    main()
