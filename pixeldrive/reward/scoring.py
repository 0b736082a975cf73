"""Scores of an estimate against the truth: rank correlation, precision / recall / F1."""

from __future__ import annotations

import numpy as np


def spearman(a: np.ndarray, b: np.ndarray) -> float:
    """Spearman's rank correlation of `a` and `b` (ties share their mean rank)."""
    def rank(x: np.ndarray) -> np.ndarray:
        order = np.argsort(x, kind="mergesort")
        r = np.empty(len(x))
        r[order] = np.arange(len(x))
        # ties share their mean rank
        _, inv, counts = np.unique(x, return_inverse=True, return_counts=True)
        sums = np.bincount(inv, r)
        return sums[inv] / counts[inv]
    return float(np.corrcoef(rank(a), rank(b))[0, 1])


def prf(pred: np.ndarray, true: np.ndarray) -> dict[str, float]:
    """Precision, recall and F1 of boolean `pred` against `true`, with the counts."""
    tp = int(np.sum(pred & true))
    fp, fn = int(np.sum(pred & ~true)), int(np.sum(~pred & true))
    p = tp / (tp + fp) if tp + fp else 1.0
    r = tp / (tp + fn) if tp + fn else 1.0
    return {"precision": p, "recall": r, "f1": 2 * p * r / (p + r) if p + r else 0.0,
            "positives": int(true.sum()), "predicted": int(pred.sum())}
