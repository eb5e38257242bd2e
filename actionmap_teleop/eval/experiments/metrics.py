"""The metric functions of the experiments (docs/METHOD.md §5–6), on any map f(x, a) -> ẋ.

A "map" here is any callable taking batched torch tensors x (B, d) and a (B, n) and
returning (B, d); nothing ties these functions to our networks, so they can be checked
on maps with known answers (a linear map, an exactly odd map).

* linearisation error of the first-order Taylor model at a = 0;
* Euler roll-outs, the reversibility gap and the soft-reversibility bounds;
* the greedy simulated user with via-points.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
import torch
from torch import Tensor
from torch.func import jacfwd, vmap

MapFn = Callable[[Tensor, Tensor], Tensor]


def regression_mse(pred: np.ndarray, target: np.ndarray) -> float:
    """Mean over samples and coordinates of the squared error."""
    return float(np.mean((np.asarray(pred, float) - np.asarray(target, float)) ** 2))


# ----------------------------------------------------------------------------- linearisation


def taylor_at_zero(f: MapFn, x: Tensor, action_dim: int) -> tuple[Tensor, Tensor]:
    """f(x, 0) (B, d) and the action Jacobian J_a(x, 0) (B, d, n), by forward-mode AD."""
    zero = torch.zeros(x.shape[0], action_dim, dtype=x.dtype)
    with torch.no_grad():
        f0 = f(x, zero)
    jac = vmap(jacfwd(lambda xi, ai: f(xi[None], ai[None])[0], argnums=1))(x, zero)
    return f0, jac.detach()


class Linearised:
    """The first-order model f(x, 0) + J_a(x, 0) a of a map, re-expanded at every state it is called with."""

    def __init__(self, f: MapFn, action_dim: int) -> None:
        self.f, self.action_dim = f, action_dim

    def __call__(self, x: Tensor, a: Tensor) -> Tensor:
        return self.candidates(x, a.unsqueeze(1))[:, 0]

    def candidates(self, x: Tensor, a: Tensor) -> Tensor:
        """(B, K, d) for K actions (B, K, n) per state: one expansion per state, not per action."""
        f0, J = taylor_at_zero(self.f, x, self.action_dim)
        return f0.unsqueeze(1) + a @ J.transpose(1, 2)


def linearised(f: MapFn, action_dim: int) -> Linearised:
    return Linearised(f, action_dim)


def _candidates(f: MapFn, x: Tensor, a: Tensor) -> Tensor:
    """f at every state (B, d) for each of its K actions (B, K, n) -> (B, K, d)."""
    if isinstance(f, Linearised):
        return f.candidates(x, a)
    b, k, n = a.shape
    return f(x.repeat_interleave(k, 0), a.reshape(b * k, n)).reshape(b, k, -1)


def unit_directions(n: int, dim: int, seed: int = 0, dtype=torch.float32) -> Tensor:
    """n random unit vectors in R^dim (seeded)."""
    g = torch.Generator().manual_seed(seed)
    u = torch.randn(n, dim, generator=g, dtype=dtype)
    return u / u.norm(dim=1, keepdim=True)


def linearization_error(f: MapFn, x: Tensor, norms: Sequence[float], action_dim: int,
                        directions: int = 8, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Per action norm r: mean over states x and random unit directions u of
    ‖f(x, r u) − f(x, 0) − J_a(x, 0) r u‖² (absolute), and that error divided by the mean
    ‖f(x, r u) − f(x, 0)‖² (relative; 0 where the map does not move)."""
    f0, J = taylor_at_zero(f, x, action_dim)
    u = unit_directions(directions, action_dim, seed, x.dtype)
    b = x.shape[0]
    xs = x.repeat_interleave(directions, 0)
    us = u.repeat(b, 1)
    f0s, Js = f0.repeat_interleave(directions, 0), J.repeat_interleave(directions, 0)
    absolute, relative = [], []
    with torch.no_grad():
        for r in norms:
            a = float(r) * us
            fa = f(xs, a)
            err = (fa - f0s - (Js @ a.unsqueeze(-1)).squeeze(-1)).pow(2).sum(1).mean()
            move = (fa - f0s).pow(2).sum(1).mean()
            absolute.append(float(err))
            relative.append(float(err / move) if float(move) > 0 else 0.0)
    return np.array(absolute), np.array(relative)


# ----------------------------------------------------------------------------- reversibility


@torch.no_grad()
def euler_rollout(f: MapFn, x0: Tensor, actions: Tensor, nu: float) -> Tensor:
    """x(k+1) = x(k) + ν f(x(k), a(k)) for actions (B, T, n); returns x(T) (B, d)."""
    x = x0.clone()
    for k in range(actions.shape[1]):
        x = x + nu * f(x, actions[:, k])
    return x


def reversed_actions(actions: Tensor) -> Tensor:
    """The undoing sequence: the negated actions in reverse order, a(T+k) = −a(T−1−k)."""
    return -actions.flip(1)


@torch.no_grad()
def reversibility_gap(f: MapFn, x0: Tensor, actions: Tensor, nu: float) -> Tensor:
    """‖x(0) − x(2T)‖ per trajectory after playing `actions` forward and then undoing them."""
    x_t = euler_rollout(f, x0, actions, nu)
    x_2t = euler_rollout(f, x_t, reversed_actions(actions), nu)
    return (x0 - x_2t).norm(dim=1)


def reversibility_bounds(nu: float, M: float, L: float, T, E: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The two bounds of docs/METHOD.md §5 for durations T (steps):
    ν M (e^{T L ν} − 1) for an exactly odd map, and (ν M + E/L)(e^{T L ν} − 1) with residual E."""
    T = np.asarray(T, dtype=float)
    with np.errstate(over="ignore"):  # T L ν past ~709: the bound is +inf, vacuous, and the table says so
        growth = np.expm1(T * L * nu)
    odd = nu * M * growth
    residual = (nu * M + (E / L if L > 0 else (math.inf if E > 0 else 0.0))) * growth
    return odd, residual


def random_action_sequences(n: int, steps: int, action_dim: int, segments: int = 10, seed: int = 0,
                            dtype=torch.float32) -> Tensor:
    """(n, steps, action_dim) unit-norm actions: a fresh random direction for each of
    `segments` equal parts of the sequence (a joystick held, then moved)."""
    segments = max(1, min(segments, steps))
    g = torch.Generator().manual_seed(seed)
    u = torch.randn(n, segments, action_dim, generator=g, dtype=dtype)
    u = u / u.norm(dim=2, keepdim=True)
    which = torch.minimum(torch.arange(steps) * segments // steps, torch.tensor(segments - 1))
    return u[:, which]


# ----------------------------------------------------------------------------- simulated user


def via_point_schedule(trajectory: np.ndarray, every: int) -> np.ndarray:
    """Via-points along a demo: every `every`-th sample after the start, and always the last."""
    idx = list(range(every, len(trajectory) - 1, every)) + [len(trajectory) - 1]
    return np.asarray(trajectory)[idx]


@torch.no_grad()
def greedy_user(f: MapFn, x0: Tensor, targets: Tensor, steps_per_target: int, final_steps: int,
                action_norms: Tensor, action_dim: int, candidates: int = 32, nu: float = 1.0,
                seed: int = 0, allow_rest: bool = True, path: list[Tensor] | None = None) -> Tensor:
    """The greedy simulated user of docs/METHOD.md §6; returns the final states (B, d), and with
    `path` a list, appends the states (B, d) of every step to it, the start first.

    x0 (B, d) start states; targets (B, V, d) via-points, the last the goal; action_norms
    (B,) the norm every sampled action is scaled to. Each target is chased for
    `steps_per_target` steps, the goal `final_steps` more. At each step K actions
    a ~ N(0, I) are drawn, scaled to the norm, and the one minimising ‖x* − x − ν f(x, a)‖²
    is applied; with allow_rest the zero action (letting go of the stick) is a candidate too.
    """
    g = torch.Generator().manual_seed(seed)
    b, n_targets = x0.shape[0], targets.shape[1]
    x = x0.clone()
    schedule = [i for i in range(n_targets) for _ in range(steps_per_target)]
    schedule += [n_targets - 1] * final_steps
    norms = action_norms.to(x.dtype).reshape(b, 1, 1)
    if path is not None:
        path.append(x.clone())
    for i in schedule:
        a = torch.randn(b, candidates, action_dim, generator=g, dtype=x.dtype)
        a = norms * a / a.norm(dim=2, keepdim=True).clamp_min(1e-12)
        if allow_rest:
            a = torch.cat([a, torch.zeros(b, 1, action_dim, dtype=x.dtype)], dim=1)
        nxt = x.unsqueeze(1) + nu * _candidates(f, x, a)  # (B, K, d)
        cost = (targets[:, i].unsqueeze(1) - nxt).pow(2).sum(2)
        x = nxt[torch.arange(b), cost.argmin(dim=1)]
        if path is not None:
            path.append(x.clone())
    return x
