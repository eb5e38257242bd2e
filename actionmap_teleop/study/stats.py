"""Statistics of the study: Kruskal–Wallis, Dunn's post-hoc test, Wilson intervals.

As in the paper, each measure (a NASA-TLX scale, a Likert item, a success indicator) is
compared across interfaces with the Kruskal–Wallis H test and, pairwise, with Dunn's
test (Dunn 1964) on the pooled ranks:

    z_ij = (mean rank_i - mean rank_j) / sqrt((N(N+1)/12 - T/(12(N-1))) (1/n_i + 1/n_j)),
    T = sum over tied groups of (t^3 - t),

two-sided p = 2 (1 - Phi(|z|)), adjusted over all k(k-1)/2 pairs with Holm's step-down
method by default (Bonferroni on request). Holm controls the family-wise error like
Bonferroni and is uniformly more powerful. These are the formulas of R's dunn.test and
of scikit-posthocs' posthoc_dunn.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from itertools import combinations

import numpy as np
from scipy import stats as sps

ALPHA = 0.05
ADJUSTMENTS = ("holm", "bonferroni", "none")


@dataclass(frozen=True)
class KruskalResult:
    h: float  # nan when undefined (every value equal, fewer than two groups)
    p: float
    df: int
    n: int
    note: str = ""

    def significant(self, alpha: float = ALPHA) -> bool:
        return bool(self.p < alpha)


@dataclass(frozen=True)
class DunnPair:
    a: str
    b: str
    z: float  # > 0: a ranks higher than b
    p: float  # unadjusted two-sided
    p_adj: float
    significant: bool


def _clean(groups: Mapping[str, Sequence[float]]) -> dict[str, np.ndarray]:
    """Finite values of each non-empty group (NaN = a missing answer, dropped)."""
    out = {}
    for name, values in groups.items():
        v = np.asarray(values, dtype=float)
        v = v[np.isfinite(v)]
        if v.size:
            out[name] = v
    return out


def kruskal(groups: Mapping[str, Sequence[float]]) -> KruskalResult:
    """Kruskal–Wallis H (tie-corrected, scipy) over the groups with data."""
    g = _clean(groups)
    n = int(sum(v.size for v in g.values()))
    if len(g) < 2:
        return KruskalResult(math.nan, math.nan, max(len(g) - 1, 0), n, "fewer than two groups with data")
    pooled = np.concatenate(list(g.values()))
    if np.all(pooled == pooled[0]):
        return KruskalResult(math.nan, math.nan, len(g) - 1, n, "all values equal")
    h, p = sps.kruskal(*g.values())
    return KruskalResult(float(h), float(p), len(g) - 1, n)


def adjust_pvalues(p: Sequence[float], method: str = "holm") -> np.ndarray:
    """Family-wise adjusted p-values (Holm step-down, Bonferroni, or none), capped at 1."""
    p = np.asarray(p, dtype=float)
    m = p.size
    if method == "none" or m == 0:
        return p.copy()
    if method == "bonferroni":
        return np.minimum(p * m, 1.0)
    if method == "holm":
        order = np.argsort(p, kind="stable")
        stepped = np.maximum.accumulate((m - np.arange(m)) * p[order])  # monotone in rank
        out = np.empty(m)
        out[order] = np.minimum(stepped, 1.0)
        return out
    raise ValueError(f"unknown adjustment {method!r} (one of {', '.join(ADJUSTMENTS)})")


def dunn(groups: Mapping[str, Sequence[float]], adjust: str = "holm", alpha: float = ALPHA) -> list[DunnPair]:
    """Dunn's pairwise test with tie correction; pairs in the groups' order."""
    g = _clean(groups)
    names = list(g)
    if len(names) < 2:
        return []
    pooled = np.concatenate([g[k] for k in names])
    N = pooled.size
    ranks = sps.rankdata(pooled)
    _, counts = np.unique(pooled, return_counts=True)
    ties = float(np.sum(counts.astype(float) ** 3 - counts))
    variance = N * (N + 1) / 12.0 - ties / (12.0 * (N - 1))
    mean_rank, start = {}, 0
    for k in names:
        mean_rank[k] = float(ranks[start : start + g[k].size].mean())
        start += g[k].size
    pairs = list(combinations(names, 2))
    z, p = [], []
    for a, b in pairs:
        if variance <= 0:  # every value equal: no evidence of any difference
            z.append(0.0)
            p.append(1.0)
            continue
        se = math.sqrt(variance * (1.0 / g[a].size + 1.0 / g[b].size))
        z.append((mean_rank[a] - mean_rank[b]) / se)
        p.append(float(2.0 * sps.norm.sf(abs(z[-1]))))
    p_adj = adjust_pvalues(p, adjust)
    return [
        DunnPair(a, b, float(zi), float(pi), float(qi), bool(qi < alpha))
        for (a, b), zi, pi, qi in zip(pairs, z, p, p_adj, strict=True)
    ]


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion; (nan, nan) for n = 0."""
    if n <= 0:
        return (math.nan, math.nan)
    if not 0 <= successes <= n:
        raise ValueError(f"successes must be in 0..{n}, got {successes}")
    zq = float(sps.norm.ppf(0.5 + confidence / 2.0))
    phat = successes / n
    denom = 1.0 + zq * zq / n
    centre = (phat + zq * zq / (2 * n)) / denom
    half = zq * math.sqrt(phat * (1 - phat) / n + zq * zq / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))
