"""Back-translation scores over letter sequences: BLEU-1..4, ROUGE-L and the letter error rate.

A "sentence" is one word's letters (a list of strings, one token per letter); a corpus is a list of
hypotheses and the list of their references, one reference per hypothesis.

- **BLEU** (Papineni et al. 2002, "BLEU: a method for automatic evaluation of machine translation",
  ACL, eqs. 1–2) at *corpus* level: clipped n-gram matches and n-gram counts are summed over the
  corpus before dividing, the brevity penalty uses the summed hypothesis length c and reference
  length r, BP = 1 if c > r else exp(1 - r/c). BLEU-N is the cumulative score with uniform weights,
  BP · exp(Σ_{n≤N} log p_n / N), as the sign-production papers report it (Saunders et al. 2020).
  No smoothing: a precision with no match makes the score 0. This is sacrebleu's
  `BLEU(tokenize="none", smooth_method="none", max_ngram_order=N, effective_order=False)` on
  space-joined letters, divided by 100 (tested).
- **ROUGE-L** (Lin 2004, "ROUGE: A package for automatic evaluation of summaries", §3.1 eqs. 2–4):
  per sentence R = LCS/|ref|, P = LCS/|hyp|, F = (1+β²)RP / (R + β²P) with β = 1 by default,
  then the mean of F over the corpus. An empty hypothesis or reference scores 0.
- **Letter error rate**: Levenshtein distance (unit insertion, deletion, substitution) summed over
  the corpus, divided by the summed reference length; it can exceed 1.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence

Sentence = Sequence[str]


def _ngrams(tokens: Sentence, n: int) -> Counter:
    return Counter(tuple(tokens[i : i + n]) for i in range(len(tokens) - n + 1))


def bleu(hyps: Sequence[Sentence], refs: Sequence[Sentence], max_order: int = 4) -> float:
    """Corpus BLEU-`max_order` in [0, 1] (see the module doc)."""
    _check_pairs(hyps, refs)
    if max_order < 1:
        raise ValueError(f"max_order must be at least 1, got {max_order}")
    matches = [0] * max_order
    totals = [0] * max_order
    c = r = 0
    for h, ref in zip(hyps, refs):
        c += len(h)
        r += len(ref)
        for n in range(1, max_order + 1):
            hn, rn = _ngrams(h, n), _ngrams(ref, n)
            matches[n - 1] += sum(min(k, rn[g]) for g, k in hn.items())
            totals[n - 1] += max(len(h) - n + 1, 0)
    if c == 0 or any(m == 0 for m in matches):
        return 0.0
    log_p = sum(math.log(m / t) for m, t in zip(matches, totals)) / max_order
    bp = 1.0 if c > r else math.exp(1.0 - r / c)
    return bp * math.exp(log_p)


def lcs_length(a: Sentence, b: Sentence) -> int:
    """Length of the longest common subsequence (dynamic programme, O(|a|·|b|))."""
    prev = [0] * (len(b) + 1)
    for x in a:
        cur = [0]
        for j, y in enumerate(b):
            cur.append(prev[j] + 1 if x == y else max(prev[j + 1], cur[j]))
        prev = cur
    return prev[-1]


def rouge_l(hyps: Sequence[Sentence], refs: Sequence[Sentence], beta: float = 1.0) -> float:
    """Mean sentence ROUGE-L F-measure in [0, 1] (see the module doc)."""
    _check_pairs(hyps, refs)
    if not hyps:
        return 0.0
    total = 0.0
    for h, ref in zip(hyps, refs):
        lcs = lcs_length(h, ref)
        if lcs == 0:
            continue
        rec, prec = lcs / len(ref), lcs / len(h)
        total += (1 + beta**2) * rec * prec / (rec + beta**2 * prec)
    return total / len(hyps)


def edit_distance(a: Sentence, b: Sentence) -> int:
    """Levenshtein distance with unit costs."""
    prev = list(range(len(b) + 1))
    for i, x in enumerate(a, 1):
        cur = [i]
        for j, y in enumerate(b, 1):
            cur.append(min(prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (x != y)))
        prev = cur
    return prev[-1]


def letter_error_rate(hyps: Sequence[Sentence], refs: Sequence[Sentence]) -> float:
    """Σ edit distance / Σ reference length (see the module doc)."""
    _check_pairs(hyps, refs)
    n = sum(len(r) for r in refs)
    if n == 0:
        raise ValueError("letter error rate of empty references")
    return sum(edit_distance(h, r) for h, r in zip(hyps, refs)) / n


def scores(hyps: Sequence[Sentence], refs: Sequence[Sentence]) -> dict[str, float]:
    """Every score under the keys `score --json` prints."""
    out = {f"bleu{n}": bleu(hyps, refs, n) for n in range(1, 5)}
    out["rouge_l"] = rouge_l(hyps, refs)
    out["ler"] = letter_error_rate(hyps, refs)
    return out


def _check_pairs(hyps: Sequence[Sentence], refs: Sequence[Sentence]) -> None:
    if len(hyps) != len(refs):
        raise ValueError(f"{len(hyps)} hypotheses for {len(refs)} references")
    for s in list(hyps) + list(refs):
        if isinstance(s, str):
            # A bare string would silently count characters of a multi-character token.
            raise TypeError("sentences are sequences of letters, not strings")
