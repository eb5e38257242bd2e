"""The native step (train.native: SCN's training step and Adam in C++) computes what the
Python fused step computes, up to rounding, on one process and split over two; it refuses
what it does not cover and bad rows. Skipped, with the reason, where it cannot be built
(no g++ or ninja)."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
import torch
from train_support import smooth_demos, write_npz

from actionmap_teleop.cli.train import main
from actionmap_teleop.maps.models import MapConfig, build_map
from actionmap_teleop.train.fused import FusedStep
from actionmap_teleop.train.loop import train_map
from actionmap_teleop.train.native import NativeUnavailableError, adam, load
from actionmap_teleop.train.settings import TrainSettings

torch.set_num_threads(1)
SMALL = MapConfig(encoder_hidden=64, scn_phi=16, scn_hidden=(16,))
# Widths that are no multiple of a vector (8 or 16 floats): the vector kernels' tails and fallbacks.
ODD_WIDTHS = MapConfig(encoder_hidden=37, scn_phi=13, scn_hidden=(11, 20))


@pytest.fixture(scope="module", autouse=True)
def native_module():
    try:
        return load()  # the first build takes about 30 s
    except NativeUnavailableError as err:
        pytest.skip(str(err))


def relative_error(a: torch.Tensor, b: torch.Tensor) -> float:
    return float((a - b).abs().max() / b.abs().max())


def rows(n: int, seed: int = 0) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    return torch.cat([torch.randn(n, 7, generator=g), 0.3 * torch.randn(n, 7, generator=g)], dim=1)


@pytest.mark.parametrize("odd", [False, True], ids=["plain", "odd"])
@pytest.mark.parametrize("cfg", [MapConfig(), SMALL, ODD_WIDTHS], ids=["default", "small", "odd-widths"])
def test_native_gradients_and_losses_match_the_python_step(cfg, odd):
    torch.manual_seed(0)
    enc, dec = build_map("scn", cfg)
    py = FusedStep(copy.deepcopy(enc), copy.deepcopy(dec), lr=1e-3, odd=odd)
    cx = FusedStep(copy.deepcopy(enc), copy.deepcopy(dec), lr=1e-3, odd=odd, native=True)
    u = rows(600)
    for start in (0, 256, 512, 0):  # the third batch is short (88 rows)
        b = u[start : start + 256]
        py.step(b, b[:, :7], b[:, 7:])
        cx.step(b, b[:, :7], b[:, 7:])
        assert cx.take_loss_sum() == pytest.approx(py.take_loss_sum(), rel=1e-5)
        assert relative_error(cx.flat.param.grad, py.flat.param.grad) < 1e-4
        assert cx.flat.param.grad.abs().min() >= 0 and torch.isfinite(cx.flat.param.grad).all()
    # Four Adam steps of lr 1e-3 later the weights agree to a tenth of a step (Adam divides by
    # |∂|, so where a gradient is ~eps its rounding shows in the step; the gradients are checked above).
    assert (cx.flat.param.data - py.flat.param.data).abs().max() < 1e-4


def test_native_gradient_of_a_split_batch_is_the_sum_of_its_parts():
    torch.manual_seed(0)
    enc, dec = build_map("scn", SMALL)
    step = FusedStep(enc, dec, lr=1e-3, odd=False, native=True)
    u = rows(256)
    step.gradients(u, None, None, 256)
    whole = step.flat.param.grad.clone()
    step.gradients(u[:100], None, None, 256)
    first = step.flat.param.grad.clone()
    step.gradients(u[100:], None, None, 256)
    assert relative_error(first + step.flat.param.grad, whole) < 1e-5


def test_native_adam_matches_torch_adam_on_the_sum_with_the_other_gradients():
    g = torch.Generator().manual_seed(0)
    p0, grads = torch.randn(1000, generator=g), [torch.randn(1000, generator=g) for _ in range(3)]
    ref_p = p0.clone().requires_grad_()
    ref = torch.optim.Adam([ref_p], lr=1e-3)
    p, m, v = p0.clone(), torch.zeros(1000), torch.zeros(1000)
    for t in range(1, 6):
        others = [grads[1] * t, grads[2] * t][: t % 3]  # with 0, 1 and 2 other gradients
        adam(p, grads[0] * t, m, v, others, 0, 1000, t, 1e-3, 0.9, 0.999, 1e-8)
        ref_p.grad = (grads[0] + sum(grads[1 : 1 + t % 3])) * t
        ref.step()
    assert torch.allclose(p, ref_p.detach(), rtol=0, atol=1e-6)
    # A part: only elements [100, 300) change.
    q = p0.clone()
    adam(q, grads[0].clone(), torch.zeros(1000), torch.zeros(1000), [], 100, 300, 1, 1e-3, 0.9, 0.999, 1e-8)
    changed = (q != p0).nonzero().flatten()
    assert changed.min() >= 100 and changed.max() < 300 and len(changed) > 150


def test_native_step_refuses_rows_of_the_wrong_shape():
    enc, dec = build_map("scn", SMALL)
    step = FusedStep(enc, dec, lr=1e-3, odd=False, native=True)
    u = rows(64)
    for bad in (u[:, :13].contiguous(), u.t().contiguous().t(), u.double(), u[:0]):
        with pytest.raises(ValueError, match="contiguous"):
            step.gradients(bad, None, None, 64)
    assert not step.flat.param.grad.any()  # nothing was written


def test_native_training_split_over_two_processes_matches_python_on_one():
    # Both objectives' native gradients and the split gradient sum are checked above, the
    # data-parallel fused step in test_train_data_parallel; this is the native step in workers.
    rng = np.random.default_rng(1)
    x = rng.standard_normal((700, 7))
    xd = 0.01 * np.tanh(x @ rng.standard_normal((7, 7)))
    runs = [train_map(TrainSettings("scn", epochs=3, lipschitz=1.5, odd_loss=True, processes=p, native=p > 1),
                      x[:600], xd[:600], x[600:], xd[600:], SMALL)
            for p in (1, 2)]
    np.testing.assert_allclose([h.train_loss for h in runs[1].history],
                               [h.train_loss for h in runs[0].history], rtol=1e-4)
    for p, q in zip(runs[0].decoder.parameters(), runs[1].decoder.parameters(), strict=True):
        torch.testing.assert_close(q, p, rtol=0, atol=1e-4)


@pytest.mark.parametrize("kind", ["ae", "scl"])
def test_native_refuses_what_it_does_not_cover(kind):
    enc, dec = build_map(kind, SMALL)
    with pytest.raises(ValueError, match="native step covers SCN"):
        FusedStep(enc, dec, lr=1e-3, odd=False, native=True)


def test_train_native_writes_it_in_the_report_and_refuses_other_maps(tmp_path, capsys):
    data = write_npz(tmp_path / "demos.npz", smooth_demos())
    out = tmp_path / "native.pt"
    common = ["--data", data, "--epochs", "2", "--no-progress", "--native", "--out", str(out)]
    assert main([*common, "--map", "scn", "--odd-loss"]) == 0
    report = json.loads((tmp_path / "native.report.json").read_text())
    assert report["training"]["native"] is True and report["request"]["odd_loss"] is True
    assert main([*common, "--map", "ae"]) == 2
    assert "--native covers SCN maps, in fp32" in capsys.readouterr().err


def test_a_nan_in_the_rows_makes_the_native_loss_nan_not_a_number():
    """The vector tanh keeps NaN (a clamp could turn it into ±1 and hide a diverged run from the
    pipeline's non-finite-loss stop)."""
    torch.manual_seed(0)
    enc, dec = build_map("scn", SMALL)
    step = FusedStep(enc, dec, lr=1e-3, odd=False, native=True)
    u = rows(64)
    u[5, 3] = float("nan")
    step.gradients(u, None, None, 64)
    assert torch.isnan(step.loss_sum)
    assert torch.isnan(step.flat.param.grad).any()
