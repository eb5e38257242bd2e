"""Kruskal–Wallis, Dunn's post-hoc test (tie-corrected, Holm/Bonferroni) and Wilson intervals."""

from __future__ import annotations

import math

import pytest

from actionmap_teleop.study.stats import adjust_pvalues, dunn, kruskal, wilson_interval


def test_kruskal_hand_computed() -> None:
    # Ranks 1..9 in three groups of 3: H = 12/(9*10) * 3 * (2^2 + 5^2 + 8^2) - 3*10 = 7.2,
    # chi-square with 2 df: p = exp(-H/2).
    r = kruskal({"a": [1, 2, 3], "b": [4, 5, 6], "c": [7, 8, 9]})
    assert r.h == pytest.approx(7.2) and r.df == 2 and r.n == 9
    assert r.p == pytest.approx(math.exp(-3.6))
    assert r.significant()
    assert math.isnan(kruskal({"a": [3, 3], "b": [3, 3]}).p)
    assert kruskal({"a": [1, 2], "b": []}).note == "fewer than two groups with data"
    assert kruskal({"a": [1, 2, float("nan")], "b": [3, 4]}).n == 4  # NaN = no answer


def test_dunn_hand_computed_without_ties() -> None:
    # Mean ranks 2, 5, 8; variance N(N+1)/12 = 7.5; SE = sqrt(7.5 * (1/3 + 1/3)) = sqrt(5).
    pairs = dunn({"a": [1, 2, 3], "b": [4, 5, 6], "c": [7, 8, 9]}, adjust="none")
    z = {(p.a, p.b): p.z for p in pairs}
    assert z[("a", "b")] == pytest.approx(-3 / math.sqrt(5))
    assert z[("a", "c")] == pytest.approx(-6 / math.sqrt(5))
    p = {(q.a, q.b): q.p for q in pairs}
    assert p[("a", "b")] == pytest.approx(0.179712, abs=1e-6)
    assert p[("a", "c")] == pytest.approx(0.007290, abs=1e-6)
    holm = {(q.a, q.b): q.p_adj for q in dunn({"a": [1, 2, 3], "b": [4, 5, 6], "c": [7, 8, 9]})}
    # Holm: smallest p x 3, the next two x 2 (kept monotone).
    assert holm[("a", "c")] == pytest.approx(3 * 0.0072904, abs=1e-6)
    assert holm[("a", "b")] == holm[("b", "c")] == pytest.approx(2 * 0.1797125, abs=1e-6)


def test_dunn_hand_computed_with_ties() -> None:
    # Pooled 1,1,2,2,3,3,3,4,5 -> ranks 1.5,1.5,3.5,3.5,6,6,6,8,9; mean ranks 13/6, 31/6, 23/3.
    # Tie term sum(t^3 - t) = 6 + 6 + 24 = 36; variance 7.5 - 36/(12*8) = 7.125.
    pairs = dunn({"a": [1, 1, 2], "b": [2, 3, 3], "c": [3, 4, 5]}, adjust="none")
    se = math.sqrt(7.125 * 2 / 3)
    assert [p.z for p in pairs] == pytest.approx(
        [(13 / 6 - 31 / 6) / se, (13 / 6 - 23 / 3) / se, (31 / 6 - 23 / 3) / se]
    )
    assert [p.significant for p in pairs] == [False, True, False]


def test_dunn_matches_scikit_posthocs() -> None:
    # Reference: scikit_posthocs.posthoc_dunn on these data (checked once, not a dependency).
    groups = {
        "ms": [3, 4, 4, 5, 5, 5, 6, 2],
        "A": [5, 6, 6, 7, 7, 4, 6],
        "B": [2, 3, 3, 4, 2, 3, 5, 4, 3],
        "C": [1, 2, 2, 2, 3, 1],
    }
    reference = {
        "none": [0.09873192, 0.20210657, 0.00646277, 0.00343916, 2.922e-05, 0.10640565],
        "holm": [0.29619577, 0.29619577, 0.02585107, 0.01719581, 0.00017529, 0.29619577],
        "bonferroni": [0.59239154, 1.0, 0.03877661, 0.02063497, 0.00017529, 0.63843388],
    }
    for method, expected in reference.items():
        pairs = dunn(groups, adjust=method)
        assert [(p.a, p.b) for p in pairs] == [
            ("ms", "A"),
            ("ms", "B"),
            ("ms", "C"),
            ("A", "B"),
            ("A", "C"),
            ("B", "C"),
        ]
        assert [p.p_adj for p in pairs] == pytest.approx(expected, abs=1e-7)
    assert [p.significant for p in dunn(groups)] == [False, False, True, True, True, False]


def test_adjustments() -> None:
    p = [0.01, 0.04, 0.03, 0.5]
    assert list(adjust_pvalues(p, "bonferroni")) == pytest.approx([0.04, 0.16, 0.12, 1.0])
    assert list(adjust_pvalues(p, "holm")) == pytest.approx([0.04, 0.09, 0.09, 0.5])
    with pytest.raises(ValueError, match="unknown adjustment"):
        adjust_pvalues(p, "sidak")


def test_wilson_interval_known_values() -> None:
    assert wilson_interval(8, 10) == pytest.approx((0.4902, 0.9433), abs=1e-4)
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    lo, hi = wilson_interval(10, 10)
    assert lo == pytest.approx(0.7225, abs=1e-4) and hi == pytest.approx(1.0)
    assert all(math.isnan(v) for v in wilson_interval(0, 0))
    with pytest.raises(ValueError):
        wilson_interval(11, 10)
