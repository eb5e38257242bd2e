"""Statistics of the study: within-subjects tests (the default), the paper's tests, intervals.

Every participant uses every interface, so the default analysis is within subjects:
Friedman's test (scipy.stats.friedmanchisquare) on one score per participant and
interface (complete cases: participants with a score for every interface), followed,
only when it is significant, by pairwise Wilcoxon signed-rank tests
(scipy.stats.wilcoxon, two-sided, zero differences dropped) with Holm's adjustment over
the k(k-1)/2 pairs. `min_friedman_p` and `min_wilcoxon_p` give the smallest p-value
these tests can reach with n participants, so that a study too small to find anything
can say so.

As in the paper, each measure (a NASA-TLX scale, a Likert item, a success indicator) is
compared across interfaces with the Kruskal–Wallis H test and, pairwise, with Dunn's
test (Dunn 1964) on the pooled ranks:

    z_ij = (mean rank_i - mean rank_j) / sqrt((N(N+1)/12 - T/(12(N-1))) (1/n_i + 1/n_j)),
    T = sum over tied groups of (t^3 - t),

two-sided p = 2 (1 - Phi(|z|)), adjusted over all k(k-1)/2 pairs with Holm's step-down
method by default (Bonferroni on request). Holm controls the family-wise error like
Bonferroni and is uniformly more powerful. These are the formulas of R's dunn.test and
of scikit-posthocs' posthoc_dunn. Kruskal–Wallis and Dunn treat the interfaces as
independent groups, which a within-subjects design is not; they are kept to reproduce
the paper's analysis.

Success rates: `mean_ci` is the mean of per-participant rates with a t-interval over
participants (the participant is the unit); `wilson_interval` is for pooled trials.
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
MIN_PARTICIPANTS = 5  # fewer complete participants than this: a warning, whatever the p-values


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


# --- within subjects ------------------------------------------------------------------


@dataclass(frozen=True)
class CompleteCases:
    participants: list[int]  # those with a finite score for every interface, sorted
    matrix: np.ndarray  # participants x interfaces
    dropped: list[int]  # participants with some score but not all


def complete_cases(scores: Mapping[str, Mapping[int, float]], interfaces: Sequence[str]) -> CompleteCases:
    """Participants with a finite score for every interface (scores: interface -> {participant: value})."""
    seen = sorted({pid for i in interfaces for pid in scores.get(i, {})})
    keep, dropped = [], []
    for pid in seen:
        row = [float(scores.get(i, {}).get(pid, math.nan)) for i in interfaces]
        (keep if all(math.isfinite(v) for v in row) else dropped).append(pid)
    matrix = np.array([[float(scores[i][pid]) for i in interfaces] for pid in keep], dtype=float).reshape(
        len(keep), len(interfaces)
    )
    return CompleteCases(keep, matrix, dropped)


@dataclass(frozen=True)
class FriedmanResult:
    chi2: float  # nan when undefined
    p: float
    df: int
    n: int  # complete participants
    dropped: int  # participants left out for lack of a score on some interface
    min_p: float  # smallest p this test can give with n participants and df + 1 interfaces
    note: str = ""

    def significant(self, alpha: float = ALPHA) -> bool:
        return bool(self.p < alpha)


def min_friedman_p(n: int, k: int) -> float:
    """Smallest p of scipy's Friedman test for n participants, k interfaces (all rank alike)."""
    if n < 2 or k < 3:
        return math.nan
    ranks = np.tile(np.arange(1.0, k + 1), (n, 1))
    return float(sps.friedmanchisquare(*ranks.T).pvalue)


def min_wilcoxon_p(n: int) -> float:
    """Smallest two-sided p of scipy's Wilcoxon signed-rank test with n non-zero differences."""
    if n < 1:
        return math.nan
    return float(sps.wilcoxon(np.arange(1.0, n + 1)).pvalue)


def friedman(scores: Mapping[str, Mapping[int, float]], interfaces: Sequence[str]) -> FriedmanResult:
    """Friedman's chi-square (scipy, tie-corrected) over the complete cases."""
    cases = complete_cases(scores, interfaces)
    n, k = len(cases.participants), len(interfaces)
    base = dict(df=max(k - 1, 0), n=n, dropped=len(cases.dropped), min_p=min_friedman_p(n, k))
    if k < 3:
        return FriedmanResult(math.nan, math.nan, note="needs three or more interfaces", **base)
    if n < 2:
        return FriedmanResult(math.nan, math.nan, note="fewer than two complete participants", **base)
    if all(np.all(row == row[0]) for row in cases.matrix):
        return FriedmanResult(
            math.nan, math.nan, note="every participant scored all interfaces alike", **base
        )
    r = sps.friedmanchisquare(*cases.matrix.T)
    return FriedmanResult(float(r.statistic), float(r.pvalue), **base)


@dataclass(frozen=True)
class WilcoxonPair:
    a: str
    b: str
    n: int  # complete participants
    nonzero: int  # of them with a != b (the test's sample size)
    median_diff: float  # median of a - b over the complete participants
    w: float  # scipy's statistic: the smaller of the signed-rank sums; nan when every difference is 0
    p: float  # unadjusted two-sided
    p_adj: float
    significant: bool


def wilcoxon_method(d: np.ndarray) -> str:
    """scipy's exact null distribution without ties or zero differences, else the normal
    approximation with the tie correction. (scipy's default with ties is a permutation test
    over all 2^n sign flips: 2 s a pair at n = 12, minutes for a report.)"""
    nonzero = np.abs(d[d != 0])
    return "exact" if len(nonzero) == len(d) and len(np.unique(nonzero)) == len(nonzero) else "asymptotic"


def wilcoxon_pairs(
    scores: Mapping[str, Mapping[int, float]],
    interfaces: Sequence[str],
    adjust: str = "holm",
    alpha: float = ALPHA,
) -> list[WilcoxonPair]:
    """Pairwise Wilcoxon signed-rank tests on the complete cases, adjusted over all pairs."""
    cases = complete_cases(scores, interfaces)
    if len(interfaces) < 2 or not cases.participants:
        return []
    col = {name: cases.matrix[:, j] for j, name in enumerate(interfaces)}
    pairs = list(combinations(interfaces, 2))
    rows = []
    for a, b in pairs:
        d = col[a] - col[b]
        nonzero = int(np.count_nonzero(d))
        if nonzero == 0:  # no participant told them apart: no evidence of a difference
            w, p = math.nan, 1.0
        else:
            r = sps.wilcoxon(col[a], col[b], method=wilcoxon_method(d))
            w, p = float(r.statistic), float(r.pvalue)
        rows.append((a, b, nonzero, float(np.median(d)), w, p))
    p_adj = adjust_pvalues([r[-1] for r in rows], adjust)
    return [
        WilcoxonPair(a, b, len(cases.participants), nz, md, w, p, float(q), bool(q < alpha))
        for (a, b, nz, md, w, p), q in zip(rows, p_adj, strict=True)
    ]


def min_wilcoxon_p_adjusted(n: int, pairs: int, adjust: str = "holm") -> float:
    """Smallest adjusted p any pair can get: the smallest raw p times the pairs (Holm, Bonferroni)."""
    p = min_wilcoxon_p(n)
    if not math.isfinite(p) or adjust == "none" or pairs <= 1:
        return p
    return min(1.0, p * pairs)


def participants_needed(alpha: float, k: int, adjust: str = "holm", limit: int = 200) -> int:
    """Fewest complete participants for which Friedman and an adjusted Wilcoxon pair can reach p < alpha."""
    pairs = k * (k - 1) // 2
    for n in range(2, limit + 1):
        if (k < 3 or min_friedman_p(n, k) < alpha) and min_wilcoxon_p_adjusted(n, pairs, adjust) < alpha:
            return n
    return limit


def mean_ci(values: Sequence[float], confidence: float = 0.95) -> tuple[float, float, float]:
    """(mean, lo, hi): Student-t interval of the mean, clipped to [0, 1]; (mean, nan, nan) for n < 2.

    Meant for per-participant rates; the clip keeps the interval inside the rates' range.
    """
    v = np.asarray(list(values), dtype=float)
    v = v[np.isfinite(v)]
    if not v.size:
        return (math.nan, math.nan, math.nan)
    m = float(v.mean())
    if v.size < 2:
        return (m, math.nan, math.nan)
    half = float(sps.t.ppf(0.5 + confidence / 2.0, v.size - 1) * v.std(ddof=1) / math.sqrt(v.size))
    return (m, max(0.0, m - half), min(1.0, m + half))
