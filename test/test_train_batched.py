"""K maps trained batched (train.batched: stacked weights, batched GEMMs) are the maps train_map trains
one at a time: the same initial weights and mini-batches per seed, the same losses per epoch, the
same best-validation checkpoint and early stop per map, weights equal up to rounding (the native
step's tolerance, test_train_native.py). Refuses what it does not cover."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from actionmap_teleop.maps.models import MapConfig
from actionmap_teleop.train.batched import train_maps_batched
from actionmap_teleop.train.loop import train_map
from actionmap_teleop.train.settings import TrainSettings

torch.set_num_threads(1)
SMALL = MapConfig(encoder_hidden=64, ae_hidden=64, scl_hidden=64, scn_phi=16, scn_hidden=(16,))
# SCN widths that are no multiple of a vector, two hidden tensor layers (test_train_native's).
ODD_WIDTHS = MapConfig(encoder_hidden=37, scn_phi=13, scn_hidden=(11, 20))


def parts(k: int, n: int = 600, same: bool = True, seed: int = 1):
    """k (x, ẋ, x_val, ẋ_val) tuples: one data set k times, or k of the same size. The validation
    velocities come from another map than the training ones, so that the validation loss goes up
    and down and the best epochs differ between seeds (the checkpoints are exercised)."""
    out = []
    for i in range(k):
        rng = np.random.default_rng(seed + (0 if same else i))
        x = rng.standard_normal((n + 100, 7))
        A = rng.standard_normal((7, 7))
        xd = 0.01 * np.tanh(x[:n] @ A)
        xd_val = 0.01 * np.tanh(x[n:] @ (A + rng.standard_normal((7, 7))))
        out.append((x[:n], xd, x[n:], xd_val))
    return out


def weights(result) -> list[torch.Tensor]:
    return [p.detach() for p in (*result.encoder.parameters(), *result.decoder.parameters())]


def assert_same_maps(batched, alone) -> None:
    for b, a in zip(batched, alone, strict=True):
        assert b.best_epoch == a.best_epoch and len(b.history) == len(a.history)
        np.testing.assert_allclose([h.train_loss for h in b.history], [h.train_loss for h in a.history],
                                   rtol=1e-4)
        np.testing.assert_allclose([h.val_loss for h in b.history], [h.val_loss for h in a.history],
                                   rtol=1e-4)
        assert b.best_val_loss == pytest.approx(a.best_val_loss, rel=1e-4)
        assert b.action_scale == pytest.approx(a.action_scale, rel=1e-4)
        assert b.lipschitz_bound == pytest.approx(a.lipschitz_bound, rel=1e-3)
        for p, q in zip(weights(b), weights(a), strict=True):
            torch.testing.assert_close(p, q, rtol=0, atol=1e-4)


@pytest.mark.parametrize("kind", ["scn", "scl", "ae"])
@pytest.mark.parametrize("odd", [False, True], ids=["plain", "odd-loss"])
def test_batched_maps_equal_one_at_a_time(kind, odd):
    lr = 0.05 if (kind, odd) == ("scn", True) else 0.02  # with these, some best epoch is not the last
    settings = [TrainSettings(kind, epochs=6, seed=s, odd_loss=odd, lr=lr) for s in range(3)]
    data = parts(3)
    batched = train_maps_batched(settings, data, SMALL)
    alone = [train_map(s, *p, map_config=SMALL) for s, p in zip(settings, data, strict=True)]
    assert_same_maps(batched, alone)
    assert len({r.best_val_loss for r in batched}) == 3  # three seeds, three different maps
    assert min(r.best_epoch for r in batched) < 6  # a checkpoint before the last epoch was restored


@pytest.mark.parametrize(("kind", "cfg"), [("scn", ODD_WIDTHS), ("scl", SMALL), ("ae", SMALL)])
def test_batched_with_projection_own_data_and_short_last_batch(kind, cfg):
    # 500 rows: a short last mini-batch (116); each map its own rows and normalisation; λ projection.
    settings = [TrainSettings(kind, epochs=3, seed=s, lipschitz=1.5, batch_size=128) for s in (4, 7)]
    data = parts(2, n=500, same=False)
    batched = train_maps_batched(settings, data, cfg)
    alone = [train_map(s, *p, map_config=cfg) for s, p in zip(settings, data, strict=True)]
    assert_same_maps(batched, alone)
    assert np.any(np.asarray(batched[0].normalisation.state_mean) != batched[1].normalisation.state_mean)


def test_one_map_stopping_early_leaves_the_others_training():
    settings = [TrainSettings("ae", epochs=4, seed=s, odd_loss=True) for s in range(3)]
    data = parts(3)
    stop_at = {0: None, 1: 2, 2: None}
    last = train_maps_batched(settings, data, SMALL, keep_last=True,
                              on_epoch=lambda k, stats: stats.epoch != stop_at[k])
    alone = [train_map(s, *p, map_config=SMALL, keep_last=True,
                       on_epoch=(lambda stats, k=k: stats.epoch != stop_at[k]))
             for k, (s, p) in enumerate(zip(settings, data, strict=True))]
    assert [len(r.history) for r in last] == [4, 2, 4]
    assert_same_maps(last, alone)
    for b, a in zip(last, alone, strict=True):  # the weights of the epoch each map stopped at
        for name, t in a.last_state["decoder"].items():
            torch.testing.assert_close(b.last_state["decoder"][name], t, rtol=0, atol=1e-4)
        assert not b.interrupted


def test_batched_refuses_what_it_does_not_cover():
    data = parts(2)
    for pinned in ({"native": True}, {"processes": 2}):
        with pytest.raises(ValueError, match="covers the fast fp32 loop on one process"):
            train_maps_batched([TrainSettings("scn", epochs=1, seed=s, **pinned) for s in range(2)], data,
                               SMALL)
    with pytest.raises(ValueError, match="must share lr"):
        train_maps_batched([TrainSettings("ae", epochs=1, lr=lr) for lr in (1e-3, 2e-3)], data, SMALL)
    with pytest.raises(ValueError, match="same size"):
        train_maps_batched([TrainSettings("ae", epochs=1, seed=s) for s in range(2)],
                           [parts(1)[0], parts(1, n=300)[0]], SMALL)
