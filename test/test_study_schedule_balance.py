"""The study schedule: balanced over participants (Williams design), reproducible from its seed."""

from __future__ import annotations

from collections import Counter
from itertools import pairwise

import pytest

from actionmap_teleop.study.protocol import (
    BASELINE,
    BASELINE_LABEL,
    TESTING,
    TRAINING,
    ProtocolConfig,
    Schedule,
    load_schedule,
    make_schedule,
    map_order,
    save_schedule,
    williams_design,
    with_trial_seconds,
)

MAPS = ("scn", "scl", "ae")


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 6])
def test_williams_design_balances_positions_and_carry_over(n: int) -> None:
    rows = williams_design(n)
    assert len(rows) == (2 * n if n % 2 and n > 1 else n)
    for row in rows:
        assert sorted(row) == list(range(n))
    per_position = len(rows) // n
    for pos in range(n):
        assert Counter(row[pos] for row in rows) == {t: per_position for t in range(n)}
    follows = Counter(pair for row in rows for pair in pairwise(row))
    if n > 1:
        assert set(follows.values()) == {len(rows) * (n - 1) // (n * (n - 1))}
        assert len(follows) == n * (n - 1)  # every ordered pair occurs


@pytest.mark.parametrize("seed", [0, 7, 20260101])
def test_each_block_of_six_participants_is_balanced(seed: int) -> None:
    for block in range(3):  # participants 1-6, 7-12, 13-18
        orders = [map_order(p, MAPS, seed) for p in range(6 * block + 1, 6 * block + 7)]
        assert len(set(map(tuple, orders))) == 6  # with three maps: every permutation once
        for pos in range(3):
            assert Counter(o[pos] for o in orders) == {m: 2 for m in MAPS}
        assert set(Counter(pair for o in orders for pair in pairwise(o)).values()) == {2}


def test_four_maps_balance_in_blocks_of_four() -> None:
    maps = ("a", "b", "c", "d")
    orders = [map_order(p, maps, 3) for p in range(1, 9)]
    for block in (orders[:4], orders[4:]):
        for pos in range(4):
            assert Counter(o[pos] for o in block) == {m: 1 for m in maps}
        assert set(Counter(pair for o in block for pair in pairwise(o)).values()) == {1}


def test_reproducible_from_seed_and_randomised_by_it(tmp_path) -> None:
    cfg = ProtocolConfig(seed=11)
    a = [make_schedule(p, cfg) for p in range(1, 13)]
    b = [make_schedule(p, ProtocolConfig(seed=11)) for p in range(1, 13)]
    assert [s.to_json() for s in a] == [s.to_json() for s in b]
    other = [make_schedule(p, ProtocolConfig(seed=12)).order for p in range(1, 13)]
    assert other != [s.order for s in a], "the seed does not change the assignment"
    seeds = {tuple(map_order(1, MAPS, seed)) for seed in range(20)}
    assert len(seeds) > 2, "participant 1 gets (nearly) the same order whatever the seed"
    save_schedule(a[4], tmp_path / "schedule.json")
    assert load_schedule(tmp_path / "schedule.json") == a[4]


def test_session_layout_baseline_first_then_blind_maps() -> None:
    s: Schedule = make_schedule(5, ProtocolConfig(seed=1))
    assert s.order[0] == BASELINE and sorted(s.order[1:]) == sorted(MAPS)
    assert len(s.trials) == 16 and [t.number for t in s.trials] == list(range(1, 17))
    assert s.labels == [BASELINE_LABEL, "A", "B", "C"]  # lettered in presentation order
    assert [s.blind[label] for label in "ABC"] == list(s.order[1:])
    for block in s.blocks():
        assert [(t.phase, t.duration_s) for t in block] == [
            (TRAINING, 120.0),
            (TRAINING, 120.0),
            (TESTING, 180.0),
            (TESTING, 180.0),
        ]
        assert len({t.interface for t in block}) == 1
        assert [t.index_in_block for t in block] == [1, 2, 3, 4]
    assert s.trials[4].display_name == "interface A" and s.trials[0].display_name == "mode switching"
    assert s.interface_of("B") == s.order[2] and s.label_of(s.order[3]) == "C"
    with pytest.raises(KeyError, match="label 'D'"):
        s.interface_of("D")
    short = with_trial_seconds(s, 2.0)
    assert {t.duration_s for t in short.trials} == {2.0} and short.order == s.order


def test_bad_protocols_are_refused() -> None:
    with pytest.raises(ValueError, match="distinct"):
        ProtocolConfig(maps=("scn", "scn"))
    with pytest.raises(ValueError, match="baseline"):
        ProtocolConfig(maps=("scn", "mode_switching"))
    with pytest.raises(ValueError, match="at least one trial"):
        ProtocolConfig(training_trials=0, testing_trials=0)
    with pytest.raises(ValueError, match="start at 1"):
        map_order(0, MAPS, 0)
