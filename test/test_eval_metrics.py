"""The experiment metrics on maps with known answers: linear maps, exactly odd maps, hand-computed bounds."""

import math
import warnings

import numpy as np
import torch

from actionmap_teleop.eval.experiments import metrics
from actionmap_teleop.maps.losses import oddness_residual
from actionmap_teleop.maps.models import MapConfig, build_map

torch.set_num_threads(1)
X = torch.randn(64, 3, generator=torch.Generator().manual_seed(0), dtype=torch.float64)


def state_linear(x, a):
    """f(x, a) = A(x) a with A nonlinear in x: linear in the action."""
    cols = torch.stack([torch.sin(x), torch.cos(2 * x) * x[:, :1]], dim=-1)  # (B, 3, 2)
    return (cols @ a.unsqueeze(-1)).squeeze(-1)


def nonlinear(x, a):
    return torch.tanh(3 * state_linear(x, a)) + 0.1 * a.pow(2).sum(1, keepdim=True)


def odd_planar(x, a):
    """Odd in a, L = 1 in x and ‖f‖ <= 1 for unit actions: (sin x0 · a0, cos x1 · a1)."""
    return torch.stack([torch.sin(x[:, 0]) * a[:, 0], torch.cos(x[:, 1]) * a[:, 1]], dim=1)


def test_linear_map_has_zero_linearisation_error_and_a_nonlinear_one_does_not():
    norms = [0.0, 0.5, 1.0, 2.0]
    absolute, relative = metrics.linearization_error(state_linear, X, norms, action_dim=2)
    assert np.all(absolute < 1e-20) and np.all(relative < 1e-15)
    absolute, relative = metrics.linearization_error(nonlinear, X, norms, action_dim=2)
    assert absolute[0] == 0.0 and np.all(absolute[1:] > 1e-3) and np.all(np.diff(absolute) > 0)
    # The linearised model of a linear map is the map itself.
    a = torch.randn(64, 2, dtype=torch.float64)
    assert torch.allclose(metrics.linearised(state_linear, 2)(X, a), state_linear(X, a), atol=1e-12)


def test_taylor_expansion_matches_the_jacobian():
    f0, J = metrics.taylor_at_zero(nonlinear, X[:4], 2)
    h = 1e-6
    for k in range(2):
        e = torch.zeros(4, 2, dtype=torch.float64)
        e[:, k] = h
        fd = (nonlinear(X[:4], e) - nonlinear(X[:4], -e)) / (2 * h)
        assert torch.allclose(J[:, :, k], fd, atol=1e-6)
    assert torch.allclose(f0, nonlinear(X[:4], torch.zeros(4, 2, dtype=torch.float64)))


def test_bounds_against_hand_computed_values():
    odd, with_e = metrics.reversibility_bounds(nu=0.001, M=2.0, L=3.0, T=[100, 1000], E=0.6)
    growth = np.array([math.exp(0.3) - 1, math.exp(3.0) - 1])  # 0.349859, 19.085537
    assert np.allclose(odd, 0.002 * growth) and np.isclose(odd[0], 6.99718e-4, rtol=1e-5)
    assert np.allclose(with_e, (0.002 + 0.2) * growth) and np.isclose(with_e[1], 3.855278, rtol=1e-5)
    odd0, e0 = metrics.reversibility_bounds(0.001, 2.0, 3.0, 100, E=0.0)
    assert odd0 == e0


def test_a_bound_past_floating_point_is_infinite_without_a_warning():
    # SCN's product bound L ~ 300 at T = 3000, ν = 0.001: e^900 overflows (evaluate printed
    # numpy's overflow warning for it); the bound is vacuous, and says so as inf
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        odd, with_e = metrics.reversibility_bounds(0.001, 9.5, 300.0, [10, 3000], E=0.0)
    assert np.isfinite(odd[0]) and odd[1] == math.inf and with_e[1] == math.inf


def test_undo_sequence_is_negated_and_reversed():
    acts = torch.arange(6.0).reshape(1, 3, 2)
    assert metrics.reversed_actions(acts).tolist() == [[[-4.0, -5.0], [-2.0, -3.0], [-0.0, -1.0]]]
    seq = metrics.random_action_sequences(5, 40, 2, segments=4, seed=1)
    assert seq.shape == (5, 40, 2) and torch.allclose(seq.norm(dim=2), torch.ones(5, 40))
    assert len(torch.unique(seq[0], dim=0)) == 4


def test_exactly_odd_map_returns_to_start_within_the_euler_bound():
    nu = 0.001
    x0 = X[:20, :2]
    for steps in (10, 100, 1000):
        acts = metrics.random_action_sequences(20, steps, 2, seed=steps, dtype=torch.float64)
        gaps = metrics.reversibility_gap(odd_planar, x0, acts, nu)
        bound, _ = metrics.reversibility_bounds(nu, M=1.0, L=1.0, T=steps)
        assert float(gaps.max()) <= bound, (steps, float(gaps.max()), bound)
        assert float(gaps.max()) > 0  # Euler steps are not exactly undone when f depends on x
    # A state-independent odd map is undone exactly; a map with a drift f(x, 0) != 0 is not.
    acts = metrics.random_action_sequences(20, 100, 2, seed=0, dtype=torch.float64)
    assert float(metrics.reversibility_gap(lambda x, a: 2 * a, x0, acts, nu).max()) < 1e-12
    drift = metrics.reversibility_gap(lambda x, a: odd_planar(x, a) + 0.5, x0, acts, nu)
    assert float(drift.min()) > 0.09  # 200 steps of 0.5·ν·√2 drift


def test_scn_decoder_is_exactly_odd_and_an_ae_is_not():
    cfg = MapConfig(state_dim=3, encoder_hidden=16, ae_hidden=16, scl_hidden=16, scn_phi=8, scn_hidden=(8,))
    torch.manual_seed(0)
    _, scn = build_map("scn", cfg)
    _, ae = build_map("ae", cfg)
    x, a = X.float(), metrics.unit_directions(64, 2, seed=3)
    assert oddness_residual(scn, x, a) == 0.0
    assert oddness_residual(ae, x, a) > 1e-3
    gaps = metrics.reversibility_gap(scn, x[:8], metrics.random_action_sequences(8, 50, 2), 0.001)
    assert float(gaps.max()) < 1e-4


def test_greedy_user_reaches_reachable_goals_and_a_frozen_map_does_not():
    x0 = torch.zeros(3, 2, dtype=torch.float64)
    goal = torch.tensor([[1.0, 0.0], [0.0, -1.0], [0.6, 0.6]], dtype=torch.float64)
    via = torch.stack([goal / 2, goal], dim=1)  # (B, 2 via-points, d)
    norms = torch.full((3,), 0.05)
    final = metrics.greedy_user(lambda x, a: a, x0, via, 20, 10, norms, 2, candidates=64, seed=0)
    assert float((final - goal).norm(dim=1).max()) < 0.05
    frozen = metrics.greedy_user(lambda x, a: 0 * a, x0, via, 20, 10, norms, 2, candidates=8)
    assert torch.equal(frozen, x0)
    lin = metrics.greedy_user(metrics.linearised(lambda x, a: a, 2), x0, via, 20, 10, norms, 2, 64, seed=0)
    assert torch.allclose(lin, final)
    assert np.allclose(metrics.via_point_schedule(np.arange(10)[:, None], 4)[:, 0], [4, 8, 9])
