"""Lipschitz projection (METHOD §4): layers capped at λ, and the reported bound holds empirically."""

import math

import pytest
import torch

from actionmap_teleop.maps.lipschitz import (
    dense_layers,
    lipschitz_bound,
    max_jacobian_norm,
    max_output_norm,
    project_lipschitz_,
)
from actionmap_teleop.maps.models import build_map

torch.set_num_threads(1)


def norm2(W: torch.Tensor) -> float:
    return float(torch.linalg.matrix_norm(W.detach().double(), ord=2))


def inflate(decoder, factor: float) -> None:
    with torch.no_grad():
        for p in decoder.parameters():
            p.mul_(factor)


@pytest.mark.parametrize("kind", ["ae", "scl", "scn"])
def test_dense_layers_end_at_the_cap_when_above_it(kind):
    lam = 1.5
    torch.manual_seed(0)
    _, dec = build_map(kind)
    inflate(dec, 3.0)
    layers = dense_layers(dec)
    with torch.no_grad():
        layers[-1].weight.mul_(0.5 / norm2(layers[-1].weight))  # one layer below the cap: left alone
    before = [norm2(m.weight) for m in layers]
    kept = layers[-1].weight.clone()
    assert sum(b > lam for b in before) >= 1
    project_lipschitz_(dec, lam, max_action_norm=1.0)
    for b, m in zip(before, layers, strict=True):
        after = norm2(m.weight)
        if b > lam:
            assert abs(after - lam) <= 1e-3, (b, after)
        else:
            assert after == pytest.approx(b, rel=1e-6)
    assert torch.equal(layers[-1].weight, kept)
    # The power-iteration vector is kept between steps, but is not part of the weights.
    assert all(hasattr(m, "lip_u") for m in layers)
    assert not any("lip_u" in k for k in dec.state_dict())


def test_scn_tensor_layers_follow_the_input_norm_aware_rule():
    lam, M = 2.0, 1.0
    torch.manual_seed(0)
    _, dec = build_map("scn")
    inflate(dec, 4.0)
    project_lipschitz_(dec, lam, max_action_norm=M)
    A = M
    for layer in dec.layers:
        hbar = layer.H.reshape(layer.out_features, -1)
        assert norm2(hbar) * A <= lam * (1 + 1e-3)
        assert norm2(hbar) * A >= lam * (1 - 1e-3)  # all were above the cap after inflating
        A = float(torch.tanh(layer.H.detach().abs().sum(dim=(1, 2))).norm())


@pytest.mark.parametrize("kind", ["ae", "scl", "scn"])
@pytest.mark.parametrize("lam", [None, 1.2])
def test_bound_is_above_the_largest_jacobian_found(kind, lam):
    torch.manual_seed(1)
    _, dec = build_map(kind)
    inflate(dec, 1.5)
    M = math.sqrt(2)
    if lam is not None:
        project_lipschitz_(dec, lam, max_action_norm=M)
    bound = lipschitz_bound(dec, M)
    states = 2 * torch.randn(32, 7, generator=torch.Generator().manual_seed(2))
    found = max_jacobian_norm(dec, states, max_action_norm=M, steps=40, lr=0.05)
    print(kind, lam, bound, found)
    assert 0 < found <= bound
    out = max_output_norm(dec, states, action_norm=1.0, steps=20)
    with torch.no_grad():
        a = torch.nn.functional.normalize(torch.randn(32, 2), dim=1)
        assert out >= float(dec(states, a).norm(dim=1).max()) * 0.5
    assert out > 0
