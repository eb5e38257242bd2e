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


@pytest.mark.parametrize("kind", ["scn", "scl", "ae"])
@pytest.mark.parametrize("odd", [False, True], ids=["plain", "odd-loss"])
def test_bf16_matmuls_train_to_the_fp32_loss(kind, odd):
    # Mixed precision: bf16 GEMM operands, fp32 weights/gradients/Adam. A short run from the
    # same start on the same batches must lower the loss and end within 2 % of the fp32 run.
    g = torch.Generator().manual_seed(0)
    x = torch.randn(1024, 7, generator=g)
    xd = 0.3 * torch.tanh(x @ torch.randn(7, 7, generator=g))
    u = torch.cat([x, xd], dim=1)
    torch.manual_seed(0)
    enc, dec = build_map(kind)
    losses = {}
    for precision in ("fp32", "bf16"):
        fused = FusedStep(copy.deepcopy(enc), copy.deepcopy(dec), lr=1e-3, odd=odd,
                          matmul_precision=precision)
        epochs = []
        for _ in range(3):
            for i in range(0, 1024, 256):
                fused.step(u[i : i + 256], x[i : i + 256], xd[i : i + 256])
            epochs.append(fused.take_loss_sum() / 4)
        losses[precision] = epochs
        assert all(np.isfinite(epochs))
    fp32, bf16 = losses["fp32"], losses["bf16"]
    assert bf16[-1] < 0.8 * bf16[0]
    assert bf16[-1] == pytest.approx(fp32[-1], rel=0.02)  # measured: within 0.2 %
    assert bf16 != fp32  # the bf16 GEMMs did run (rounding differs)


def test_precision_option_is_checked():
    enc, dec = build_map("scl", CONFIGS["small"])
    with pytest.raises(ValueError, match="unknown matmul precision"):
        FusedStep(enc, dec, lr=1e-3, odd=False, matmul_precision="fp8")
    x = np.zeros((10, 7))
    with pytest.raises(ValueError, match="needs the fast loop"):
        train_map(TrainSettings("scl", epochs=1, loop="reference", precision="bf16"), x, x, x, x)


def test_train_map_and_cli_pass_the_precision_through():
    from actionmap_teleop.cli.train import build_parser

    rng = np.random.default_rng(2)
    x = rng.standard_normal((700, 7))
    xd = 0.01 * np.tanh(x @ rng.standard_normal((7, 7)))
    runs = {p: train_map(TrainSettings("ae", epochs=2, seed=0, precision=p), x[:600], xd[:600], x[600:],
                         xd[600:], CONFIGS["default"])
            for p in ("fp32", "bf16")}
    assert runs["bf16"].settings.precision == "bf16"
    assert runs["bf16"].best_val_loss == pytest.approx(runs["fp32"].best_val_loss, rel=0.02)
    argv = ["--data", "d", "--map", "scn", "--out", "m.pt"]
    assert build_parser().parse_args(argv).precision == "auto"  # train.autotune: fp32 without bf16 hardware
    assert build_parser().parse_args([*argv, "--precision", "bf16"]).precision == "bf16"
