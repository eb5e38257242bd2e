"""The deployed map's forward for ONE state, in NumPy float64 with preallocated buffers.

The TorchScript file stays the format and `ActionMap` (TorchScript) stays the definition;
`LeanStep` reads the weights out of the loaded module once, folds the deployment
wrapper's arithmetic into them (state normalisation into the first layer, the action
scale into the first action-path layer, velocity scale and 1/(stride·sample_period) into
the last layer), and then evaluates f(q, a) in rad/s with a handful of in-place
`np.dot(..., out=)` / `np.tanh(..., out=)` calls: no tensors, no allocation per step
(about 10 NumPy calls for SCN). Biases ride along as an extra column of each weight
matrix, against a constant 1 kept at the end of each layer's input buffer.

What each kind computes (maps/models.py, `deploy`; model_file.DeployedMap):
- SCN: φ = tanh-MLP(x); W_l(x) = H_l ×₂ φ + B_l for every tensor layer at once (one
  (w+1) × Σ h_l·m_l product), then z ← tanh(W_l z) along the action path (no tanh after
  the last). Nothing additive touches the action path, so f(x, −a) = −f(x, a) bit-exactly.
- SCL: the MLP gives h(x) (d × n), its columns Gram–Schmidt orthonormalised (first column
  first, norms clamped at 1e-12), times a.
- AE: an MLP on [x, a]; with `zero_offset`, f(x, a) − f(x, 0), where f(x, 0) is kept
  while q stays the same (bit for bit: the mapper steps on every new action, at one state).

At construction the step is checked against the TorchScript module on probe states and
actions (inside and far outside the training range); a map it cannot reproduce raises
`LeanStepError`, so a caller can fall back to the TorchScript path.
"""

from __future__ import annotations

import math

import numpy as np

from .model_file import ActionMap

_F64 = np.dtype(np.float64)
PROBE_TOLERANCE = 1e-5  # rad/s; float32 TorchScript vs float64 here differ by ~1e-7


class LeanStepError(ValueError):
    """The module's weights are not laid out as a bundled kind's (or the probe disagreed)."""


def _dense_layers(state: dict[str, np.ndarray], prefix: str) -> list[tuple[np.ndarray, np.ndarray]]:
    """[(weight, bias)] of an nn.Sequential of Linear (+ Tanh) at `prefix`, in order."""
    index = sorted(int(k[len(prefix):].split(".")[0]) for k in state
                   if k.startswith(prefix) and k.endswith(".weight"))
    if not index:
        raise LeanStepError(f"no dense layers under {prefix!r}")
    return [(state[f"{prefix}{i}.weight"], state[f"{prefix}{i}.bias"]) for i in index]


class _Dense:
    """tanh(W x + b) chains with the bias as a last column: in-place, one out buffer per layer.

    `columns` states are evaluated at once (1: vectors; 2: AE's (a, 0) pair). The input
    buffer `x` holds the inputs in its first rows and 1 in its last; `out` is the last
    layer's result, and with `one_after` it too is followed by a 1 (in `out_one`).
    """

    def __init__(self, layers: list[tuple[np.ndarray, np.ndarray]], final_tanh: bool, columns: int,
                 one_after: np.dtype | None = None) -> None:
        shape = (lambda n: (n,)) if columns == 1 else (lambda n: (n, columns))
        self.mats = [np.ascontiguousarray(np.hstack([w, b[:, None]])) for w, b in layers]
        self.x = np.ones(shape(layers[0][0].shape[1] + 1))
        self.ins = [self.x]
        self.outs: list[np.ndarray] = []
        for i, (w, _) in enumerate(layers):
            if i + 1 < len(layers):
                buf = np.ones(shape(w.shape[0] + 1))
                self.ins.append(buf)  # the next layer's input
                self.outs.append(buf[:-1])  # contiguous: the first rows
            else:
                self.outs.append(np.zeros(shape(w.shape[0])))
        self.tanh = [True] * (len(layers) - 1) + [final_tanh]
        self.steps = list(zip(self.mats, self.ins, self.outs, self.tanh, strict=True))
        self.out = self.outs[-1]
        self.out_one = None
        if one_after is not None:  # the last tanh also writes its result, then a 1, in this dtype
            self.out_one = np.ones(shape(layers[-1][0].shape[0] + 1), dtype=one_after)
            self.final = (self.out_one[:-1], self.out)

    def run(self) -> np.ndarray:
        dot, tanh = np.dot, np.tanh
        for mat, x, out, squash in self.steps:
            dot(mat, x, out=out)
            if squash:
                tanh(out, out=out)
        if self.out_one is not None:
            np.copyto(*self.final)  # cheaper than tanh's own casting to another dtype
        return self.out


def _fold_normalisation(w: np.ndarray, b: np.ndarray, mean: np.ndarray, std: np.ndarray,
                        d: int) -> tuple[np.ndarray, np.ndarray]:
    """First layer on raw q: W x_n + b with x_n = (q − mean)/std  ==  (W/std) q + (b − W mean/std)."""
    w = w.copy()
    w[:, :d] = w[:, :d] / std
    return w, b - w[:, :d] @ mean


class LeanStep:
    """f(q, a) in rad/s for one state, as `ActionMap.joint_velocity` (and `zero_offset`).

    `velocity(q, a)` takes arrays (d,) and (n,), clips a to the map's max norm, raises
    ValueError for a wrong shape or a non-finite input (like ActionMap), and returns the d
    velocities as a list of floats (what MapCommand's limits work on). With zero_offset
    (AE only) it returns f(q, a) − f(q, 0).
    """

    def __init__(self, action_map: ActionMap, zero_offset: bool = False) -> None:
        meta = action_map.metadata
        self.kind = meta.kind
        self.d = d = action_map.state_dim
        self.n = action_map.action_dim
        self.max_norm = float(meta.max_action_norm)
        self.zero_offset = zero_offset and meta.kind == "ae"
        state = {k: v.detach().double().numpy().copy() for k, v in action_map.module.state_dict().items()}
        mean, std = state["state_mean"], state["state_std"]
        action_scale = float(state["action_scale"])
        out_scale = float(state["velocity_scale"]) * action_map._per_second
        if mean.shape != (d,) or std.shape != (d,):
            raise LeanStepError("normalisation buffers do not match the joints")
        if meta.kind == "scn":
            self._build_scn(state, mean, std, action_scale, out_scale)
        elif meta.kind == "scl":
            self._build_scl(state, mean, std, action_scale * out_scale)
        elif meta.kind == "ae":
            self._build_ae(state, mean, std, action_scale, out_scale)
        else:
            raise LeanStepError(f"no lean step for map kind {meta.kind!r}")
        self._check(action_map)

    # ------------------------------------------------------------ building, per kind

    def _build_scn(self, state, mean, std, action_scale, out_scale) -> None:
        phi = _dense_layers(state, "decoder.phi.")
        phi[0] = _fold_normalisation(*phi[0], mean, std, self.d)
        # φ ends in float32 for the one large product (~60 k multiply-adds; float32 halves its
        # memory traffic and time); everything else is float64.
        self.phi = _Dense(phi, final_tanh=True, columns=1, one_after=np.dtype(np.float32))
        w = phi[-1][0].shape[0]
        count = sum(1 for k in state if k.startswith("decoder.layers.") and k.endswith(".H"))
        blocks, shapes = [], []
        for i in range(count):
            H, B = state[f"decoder.layers.{i}.H"], state[f"decoder.layers.{i}.B"]  # (h, w, m), (h, m)
            if H.shape[1] != w or B.shape != (H.shape[0], H.shape[2]):
                raise LeanStepError(f"tensor layer {i} has H {H.shape}, B {B.shape} for φ width {w}")
            scale = (action_scale if i == 0 else 1.0) * (out_scale if i == count - 1 else 1.0)
            # column block [h*m] of the stacked matrix: rows 0..w-1 = H[:, j, :], row w = B
            block = np.concatenate([H.transpose(1, 0, 2).reshape(w, -1), B.reshape(1, -1)]) * scale
            blocks.append(block)
            shapes.append(B.shape)
        if not blocks or shapes[0][1] != self.n or shapes[-1][0] != self.d:
            raise LeanStepError("tensor layers do not map the action to the joints")
        self.tensor = np.ascontiguousarray(np.hstack(blocks), dtype=np.float32)  # (w+1, Σ h·m)
        self.weights32 = np.zeros(self.tensor.shape[1], dtype=np.float32)
        self.weights = np.zeros(self.tensor.shape[1])  # all W_l(x), stacked
        self.path = []  # (W_l view (h, m), z in, z out, tanh?)
        z = self.a = np.zeros(self.n)
        offset = 0
        for i, (h, m) in enumerate(shapes):
            view = self.weights[offset:offset + h * m].reshape(h, m)
            offset += h * m
            out = np.zeros(h)
            self.path.append((view, z, out, i < count - 1))
            z = out
        self.out = z
        self._forward = self._scn

    def _build_scl(self, state, mean, std, scale) -> None:
        layers = _dense_layers(state, "decoder.net.")
        layers[0] = _fold_normalisation(*layers[0], mean, std, self.d)
        w, b = layers[-1]
        if w.shape[0] != self.d * self.n:
            raise LeanStepError(f"SCL output has {w.shape[0]} rows for a {self.d}×{self.n} matrix")
        # rows reordered column-major: output column j = rows j*d .. (j+1)*d of the result
        order = np.arange(self.d * self.n).reshape(self.d, self.n).T.ravel()
        layers[-1] = (w[order], b[order])
        self.net = _Dense(layers, final_tanh=False, columns=1)
        self.cols = [self.net.out[j * self.d:(j + 1) * self.d] for j in range(self.n)]
        self.units = [np.zeros(self.d) for _ in range(self.n)]
        self.scale = scale
        self.out = np.zeros(self.d)
        self._forward = self._scl

    def _build_ae(self, state, mean, std, action_scale, out_scale) -> None:
        layers = _dense_layers(state, "decoder.net.")
        w0, b0 = _fold_normalisation(*layers[0], mean, std, self.d)
        if w0.shape[1] != self.d + self.n:
            raise LeanStepError(f"AE input has {w0.shape[1]} columns for {self.d} joints + {self.n} axes")
        w0[:, self.d:] *= action_scale
        layers[0] = (w0, b0)
        w, b = layers[-1]
        layers[-1] = (w * out_scale, b * out_scale)
        # One column at a time: OpenBLAS takes several times a matrix-vector product for
        # 2 columns (README, Benchmarks).
        self.net = _Dense(layers, final_tanh=False, columns=1)
        self._zero_q: list[float] | None = None  # the state f(q, 0) was last computed for
        self._zero_out: np.ndarray = np.zeros(self.d)
        self._forward = self._ae

    # ------------------------------------------------------------ the step

    def velocity(self, q: np.ndarray, a: np.ndarray) -> list[float]:
        """rad/s for state q (d,) and action a (n,), a clipped to the map's max norm."""
        return self.step(q, a)[0]

    def step(self, q: np.ndarray, a: np.ndarray) -> tuple[list[float], list[float]]:
        """(velocity as in `velocity`, q as a list of floats): MapCommand's limits need both."""
        if type(q) is not np.ndarray or q.dtype is not _F64:
            q = np.asarray(q, dtype=np.float64)
        if type(a) is not np.ndarray:
            a = np.asarray(a, dtype=np.float64)
        if q.shape != (self.d,) or a.shape != (self.n,):
            raise ValueError(f"expected q of shape ({self.d},) and a of shape ({self.n},), "
                             f"got {q.shape} and {a.shape}")
        al, ql = a.tolist(), q.tolist()
        norm = math.hypot(*al)  # inf when any axis is ±inf, NaN for a NaN
        if not (math.isfinite(norm) and all(map(math.isfinite, ql))):
            raise ValueError("q and a must be finite")
        if norm > self.max_norm:
            k = self.max_norm / norm
            al = [v * k for v in al]
        return self._forward(q, al), ql

    def _scn(self, q: np.ndarray, a: list[float]) -> list[float]:
        self.phi.x[:-1] = q
        self.a[:] = a
        self.phi.run()
        dot, tanh = np.dot, np.tanh
        dot(self.phi.out_one, self.tensor, out=self.weights32)  # every W_l(x) = H_l ×₂ φ + B_l
        np.copyto(self.weights, self.weights32)
        for w, z, out, squash in self.path:
            dot(w, z, out=out)
            if squash:
                tanh(out, out=out)
        return self.out.tolist()

    def _scl(self, q: np.ndarray, a: list[float]) -> list[float]:
        self.net.x[:-1] = q
        self.net.run()
        out = self.out
        out.fill(0.0)
        dot = np.dot
        for j, (col, u) in enumerate(zip(self.cols, self.units, strict=True)):
            u[:] = col
            for prev in self.units[:j]:
                u -= dot(u, prev) * prev
            u /= max(math.sqrt(dot(u, u)), 1e-12)
            out += (a[j] * self.scale) * u
        return out.tolist()

    def _ae(self, q: np.ndarray, a: list[float]) -> list[float]:
        x = self.net.x
        d = self.d
        x[:d] = q
        if self.zero_offset:
            ql = q.tolist()
            if ql != self._zero_q:
                x[d:d + self.n] = 0.0
                np.copyto(self._zero_out, self.net.run())
                self._zero_q = ql
            x[d:d + self.n] = a
            return (self.net.run() - self._zero_out).tolist()
        x[d:d + self.n] = a
        return self.net.run().tolist()

    # ------------------------------------------------------------ check against the definition

    def _check(self, action_map: ActionMap) -> None:
        meta = action_map.metadata
        rng = np.random.default_rng(0)
        mean, std = np.asarray(meta.state_mean), np.asarray(meta.state_std)
        for spread in (0.5, 3.0):
            for _ in range(4):
                q = mean + spread * std * rng.standard_normal(self.d)
                a = rng.standard_normal(self.n) * rng.choice([0.3, 1.0, 3.0])
                want = action_map.joint_velocity(q, a)
                if self.zero_offset:
                    want = want - action_map.joint_velocity(q, np.zeros(self.n))
                got = np.asarray(self.velocity(q, a))
                err = float(np.max(np.abs(got - want)))
                if not err <= PROBE_TOLERANCE:
                    raise LeanStepError(f"lean step differs from the TorchScript module by {err:.3g} rad/s")

