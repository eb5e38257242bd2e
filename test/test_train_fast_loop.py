"""The fast training step (train.fused) is the reference loop's maths: same losses, same Adam updates."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch

from actionmap_teleop.maps.losses import map_loss
from actionmap_teleop.maps.models import MapConfig, build_map
from actionmap_teleop.train.fused import FusedStep
from actionmap_teleop.train.loop import train_map
from actionmap_teleop.train.settings import TrainSettings

torch.set_num_threads(1)
# The default sizes (SCN: three tensor layers 2->32->32->7, each taking a different code path)
# and a small one with a single hidden tensor layer.
CONFIGS = {"default": MapConfig(), "small": MapConfig(encoder_hidden=64, ae_hidden=64, scl_hidden=64,
                                                      scn_phi=16, scn_hidden=(16,))}


def batches(n: int = 600, batch: int = 256):
    g = torch.Generator().manual_seed(0)
    x, xd = torch.randn(n, 7, generator=g), 0.5 * torch.randn(n, 7, generator=g)
    for start in (0, 256, 512, 0, 256):  # the last batch of each "epoch" is short (88)
        yield x[start : start + batch], xd[start : start + batch]


@pytest.mark.parametrize("size", CONFIGS)
@pytest.mark.parametrize("kind", ["scn", "scl", "ae"])
@pytest.mark.parametrize("odd", [False, True], ids=["plain", "odd-loss"])
def test_fused_steps_match_autograd_and_adam(kind, odd, size):
    torch.manual_seed(0)
    enc, dec = build_map(kind, CONFIGS[size])
    enc_f, dec_f = copy.deepcopy(enc), copy.deepcopy(dec)
    opt = torch.optim.Adam([*enc.parameters(), *dec.parameters()], lr=1e-3)
    fused = FusedStep(enc_f, dec_f, lr=1e-3, odd=odd)
    for x, xd in batches():
        loss = map_loss(enc, dec, x, xd, odd).total
        opt.zero_grad()
        loss.backward()
        opt.step()
        fused.step(torch.cat([x, xd], dim=1), x, xd)
        assert fused.take_loss_sum() == pytest.approx(loss.item(), rel=1e-5)
    for p, q in zip([*enc.parameters(), *dec.parameters()], [*enc_f.parameters(), *dec_f.parameters()],
                    strict=True):
        torch.testing.assert_close(q, p, rtol=0, atol=2e-5)  # Adam steps are ~1e-3: rounding only
    fused.flat.release()
    assert all(p.data.untyped_storage().nbytes() == p.numel() * 4 for p in dec_f.parameters())


def test_training_loops_agree_with_projection_and_regulariser():
    rng = np.random.default_rng(1)
    x = rng.standard_normal((700, 7))
    xd = 0.01 * np.tanh(x @ rng.standard_normal((7, 7)))
    runs = {}
    for loop in ("fast", "reference"):
        settings = TrainSettings("scn", epochs=3, seed=0, odd_loss=True, lipschitz=1.5, loop=loop)
        runs[loop] = train_map(settings, x[:600], xd[:600], x[600:], xd[600:], CONFIGS["small"])
    fast, ref = runs["fast"], runs["reference"]
    for a, b in zip(fast.history, ref.history, strict=True):
        assert a.train_loss == pytest.approx(b.train_loss, rel=1e-4)
        assert a.val_loss == pytest.approx(b.val_loss, rel=1e-4)
    assert fast.lipschitz_bound == pytest.approx(ref.lipschitz_bound, rel=1e-3)
    with pytest.raises(ValueError, match="unknown training loop"):
        train_map(TrainSettings("scn", epochs=1, loop="turbo"), x[:600], xd[:600], x[600:], xd[600:])
