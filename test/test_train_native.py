"""The native step (train.native: SCN's plain objective as C++ ATen calls) writes the same
bits as the Python fused step, on one process and split over two; it refuses what it
does not cover. Skipped, with the reason, where it cannot be built (no g++ or ninja)."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
import torch
from train_support import smooth_demos, write_npz

from actionmap_teleop.maps.models import MapConfig, build_map
from actionmap_teleop.maps.training import TrainConfig, train_map
from actionmap_teleop.nodes.train import main
from actionmap_teleop.train.fused import FusedStep
from actionmap_teleop.train.native import NativeUnavailableError, load

torch.set_num_threads(1)
SMALL = MapConfig(encoder_hidden=64, scn_phi=16, scn_hidden=(16,))


@pytest.fixture(scope="module", autouse=True)
def native_module():
    try:
        return load()  # the first build takes about 30 s
    except NativeUnavailableError as err:
        pytest.skip(str(err))


@pytest.mark.parametrize("cfg", [MapConfig(), SMALL], ids=["default", "small"])
def test_native_gradients_and_steps_are_bit_identical_to_python(cfg):
    torch.manual_seed(0)
    enc, dec = build_map("scn", cfg)
    py = FusedStep(copy.deepcopy(enc), copy.deepcopy(dec), lr=1e-3, odd=False)
    cx = FusedStep(copy.deepcopy(enc), copy.deepcopy(dec), lr=1e-3, odd=False, native=True)
    g = torch.Generator().manual_seed(0)
    u = torch.cat([torch.randn(600, 7, generator=g), 0.3 * torch.randn(600, 7, generator=g)], dim=1)
    for start in (0, 256, 512, 0):  # the last batch is short (88 rows)
        b = u[start : start + 256]
        py.step(b, b[:, :7], b[:, 7:])
        cx.step(b, b[:, :7], b[:, 7:])
        assert cx.take_loss_sum() == py.take_loss_sum()
        assert torch.equal(cx.flat.param.grad, py.flat.param.grad)
    assert torch.equal(cx.flat.param.data, py.flat.param.data)
    assert cx.native is not None and set(cx._native_args) == {256, 88}  # the C++ path ran


def test_native_training_split_over_two_processes_matches_python():
    rng = np.random.default_rng(1)
    x = rng.standard_normal((700, 7))
    xd = 0.01 * np.tanh(x @ rng.standard_normal((7, 7)))
    runs = [train_map("scn", x[:600], xd[:600], x[600:], xd[600:],
                      TrainConfig(epochs=3, lipschitz=1.5, processes=2, native=native), SMALL)
            for native in (False, True)]
    assert [h.train_loss for h in runs[1].history] == [h.train_loss for h in runs[0].history]
    for p, q in zip(runs[0].decoder.parameters(), runs[1].decoder.parameters(), strict=True):
        assert torch.equal(p, q)


@pytest.mark.parametrize(("kind", "odd", "precision"), [("ae", False, "fp32"), ("scl", False, "fp32"),
                                                         ("scn", True, "fp32"), ("scn", False, "bf16")])
def test_native_refuses_what_it_does_not_cover(kind, odd, precision):
    enc, dec = build_map(kind, SMALL)
    with pytest.raises(ValueError, match="native step covers SCN"):
        FusedStep(enc, dec, lr=1e-3, odd=odd, matmul_precision=precision, native=True)


def test_train_native_writes_it_in_the_report_and_refuses_the_odd_loss(tmp_path, capsys):
    data = write_npz(tmp_path / "demos.npz", smooth_demos())
    out = tmp_path / "native.pt"
    common = ["--data", data, "--map", "scn", "--epochs", "2", "--no-progress", "--native", "--out", str(out)]
    assert main(common) == 0
    assert json.loads((tmp_path / "native.report.json").read_text())["training"]["native"] is True
    assert main([*common, "--odd-loss"]) == 2
    assert "--native covers SCN maps without --odd-loss" in capsys.readouterr().err
