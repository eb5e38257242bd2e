"""Pairwise Wilcoxon signed-rank tests with Holm's adjustment equal a direct computation."""

from __future__ import annotations

from itertools import combinations

import numpy as np
import pytest
from scipy import stats as sps

from actionmap_teleop.study.stats import (
    min_wilcoxon_p,
    min_wilcoxon_p_adjusted,
    participants_needed,
    wilcoxon_method,
    wilcoxon_pairs,
)

INTERFACES = ["ms", "a", "b", "c"]


def _scores() -> tuple[dict[str, dict[int, float]], np.ndarray]:
    rng = np.random.default_rng(11)
    m = rng.normal(0, 1, size=(10, 4)) + np.array([0.0, 1.5, 0.4, -0.3])
    m[2, 1] = m[2, 0]  # one zero difference (dropped by the test)
    scores = {name: {pid: float(m[pid - 1, j]) for pid in range(1, 11)} for j, name in enumerate(INTERFACES)}
    scores["b"][11] = 0.0  # incomplete participant: not in any pair
    return scores, m


def _holm(p: list[float]) -> list[float]:
    """Holm's step-down method written out: sort, multiply by m, m-1, ..., keep monotone, cap at 1."""
    order = sorted(range(len(p)), key=lambda i: p[i])
    out, running = [0.0] * len(p), 0.0
    for rank, i in enumerate(order):
        running = max(running, (len(p) - rank) * p[i])
        out[i] = min(running, 1.0)
    return out


def test_wilcoxon_holm_equals_direct_computation() -> None:
    scores, m = _scores()
    pairs = wilcoxon_pairs(scores, INTERFACES)
    direct = [sps.wilcoxon(m[:, i], m[:, j], method=wilcoxon_method(m[:, i] - m[:, j]))
              for i, j in combinations(range(4), 2)]
    assert [(q.a, q.b) for q in pairs] == list(combinations(INTERFACES, 2))
    assert [q.p for q in pairs] == pytest.approx([d.pvalue for d in direct], rel=1e-12)
    assert [q.w for q in pairs] == pytest.approx([d.statistic for d in direct])
    assert [q.p_adj for q in pairs] == pytest.approx(_holm([d.pvalue for d in direct]), rel=1e-12)
    assert [q.significant for q in pairs] == [q.p_adj < 0.05 for q in pairs]
    assert any(q.significant for q in pairs) and not all(q.significant for q in pairs)
    ms_a = pairs[0]
    assert (ms_a.n, ms_a.nonzero) == (10, 9) and ms_a.median_diff == pytest.approx(
        np.median(m[:, 0] - m[:, 1])
    )


def test_wilcoxon_holm_matches_statsmodels() -> None:
    multitest = pytest.importorskip(
        "statsmodels.stats.multitest", reason="statsmodels (requirements-dev.txt)"
    )
    scores, _ = _scores()
    pairs = wilcoxon_pairs(scores, INTERFACES)
    reject, p_adj, _, _ = multitest.multipletests([q.p for q in pairs], alpha=0.05, method="holm")
    assert [q.p_adj for q in pairs] == pytest.approx(list(p_adj), rel=1e-12)
    assert [q.significant for q in pairs] == list(reject)


def test_identical_pair_and_smallest_p() -> None:
    same = {"a": {1: 1.0, 2: 2.0, 3: 3.0}, "b": {1: 1.0, 2: 2.0, 3: 3.0}}
    (pair,) = wilcoxon_pairs(same, ["a", "b"])
    assert pair.nonzero == 0 and pair.p == 1.0 and not pair.significant
    # All differences of one sign: the exact two-sided p is 2 / 2^n.
    assert [min_wilcoxon_p(n) for n in (5, 6, 8)] == pytest.approx([2 / 2**5, 2 / 2**6, 2 / 2**8])
    assert min_wilcoxon_p_adjusted(7, 6) == pytest.approx(6 * 2 / 2**7)  # 0.094: nothing can pass Holm
    assert participants_needed(0.05, 4) == 8  # 6 * 2 / 2^8 = 0.047
