"""The back-translation scores against values worked by hand, and BLEU against sacrebleu."""

import math
import random

import pytest

from stgt_train import metrics

W = list  # a word's letters: W("ABCD") == ["A", "B", "C", "D"]


def test_bleu_by_hand():
    # hyp ABCD, ref ABCE: p1 = 3/4, p2 = 2/3 (AB, BC), p3 = 1/2 (ABC), p4 = 0/1; c = r, BP = 1.
    h, r = [W("ABCD")], [W("ABCE")]
    assert metrics.bleu(h, r, 1) == pytest.approx(0.75)
    assert metrics.bleu(h, r, 2) == pytest.approx(math.sqrt(0.75 * 2 / 3))
    assert metrics.bleu(h, r, 3) == pytest.approx((0.75 * 2 / 3 * 0.5) ** (1 / 3))
    assert metrics.bleu(h, r, 4) == 0.0  # no smoothing


def test_bleu_brevity_penalty_and_clipping():
    # Every n-gram of AB is in ABCD, but c = 2 < r = 4: BP = exp(1 - 4/2).
    assert metrics.bleu([W("AB")], [W("ABCD")], 2) == pytest.approx(math.exp(-1))
    # AAAA against AB: the unigram A is counted at most once; c > r so BP = 1.
    assert metrics.bleu([W("AAAA")], [W("AB")], 1) == pytest.approx(0.25)


def test_bleu_is_corpus_level():
    # Counts are summed before dividing: p1 = (3+2)/(4+2), p2 = (2+1)/(3+1), BP = exp(1 - 8/6).
    h, r = [W("ABCD"), W("AB")], [W("ABCE"), W("ABCD")]
    bp = math.exp(1 - 8 / 6)
    assert metrics.bleu(h, r, 1) == pytest.approx(bp * 5 / 6)
    assert metrics.bleu(h, r, 2) == pytest.approx(bp * math.sqrt(5 / 6 * 3 / 4))


def test_rouge_l_by_hand():
    # ABCD/ACBD: LCS 3, R = P = 3/4. AB/ABCD: LCS 2, R = 1/2, P = 1, F1 = 2/3.
    assert metrics.lcs_length(W("ABCD"), W("ACBD")) == 3
    h, r = [W("ABCD"), W("AB")], [W("ACBD"), W("ABCD")]
    assert metrics.rouge_l(h, r) == pytest.approx((0.75 + 2 / 3) / 2)
    # β weights recall: F = (1+β²)RP/(R+β²P) = 5·(1/2)/(1/2 + 4) for β = 2.
    assert metrics.rouge_l([W("AB")], [W("ABCD")], beta=2.0) == pytest.approx(2.5 / 4.5)
    assert metrics.rouge_l([[]], [W("AB")]) == 0.0


def test_letter_error_rate_by_hand():
    assert metrics.edit_distance(W("kitten"), W("sitting")) == 3
    assert metrics.edit_distance([], W("abc")) == 3
    # ABCD/ACBD: two substitutions; AB/ABCD: two insertions; (2 + 2) / (4 + 4).
    h, r = [W("ABCD"), W("AB")], [W("ACBD"), W("ABCD")]
    assert metrics.letter_error_rate(h, r) == pytest.approx(0.5)
    # Insertions can push it past 1.
    assert metrics.letter_error_rate([W("XYZW")], [W("A")]) == pytest.approx(4.0)


def test_scores_keys_and_checks():
    s = metrics.scores([W("ABC")], [W("ABC")])
    assert s == {"bleu1": 1.0, "bleu2": 1.0, "bleu3": 1.0, "bleu4": 0.0, "rouge_l": 1.0, "ler": 0.0}
    with pytest.raises(ValueError):
        metrics.bleu([W("A")], [])
    with pytest.raises(TypeError):
        metrics.bleu(["AB"], ["AB"])


def test_bleu_matches_sacrebleu():
    sacrebleu = pytest.importorskip("sacrebleu")
    rng = random.Random(7)
    refs = [[rng.choice("ABCDE") for _ in range(rng.randint(4, 10))] for _ in range(60)]
    hyps = []
    for ref in refs:
        h = list(ref)
        for _ in range(rng.randint(0, 3)):
            op = rng.randrange(3)
            i = rng.randrange(len(h) + 1)
            if op == 0:
                h.insert(i, rng.choice("ABCDE"))
            elif h and i < len(h):
                if op == 1:
                    del h[i]
                else:
                    h[i] = rng.choice("ABCDE")
        hyps.append(h)
    for n in range(1, 5):
        ref_bleu = sacrebleu.metrics.BLEU(
            tokenize="none", smooth_method="none", max_ngram_order=n, effective_order=False
        ).corpus_score([" ".join(h) for h in hyps], [[" ".join(r) for r in refs]])
        assert metrics.bleu(hyps, refs, n) == pytest.approx(ref_bleu.score / 100, abs=1e-9)
