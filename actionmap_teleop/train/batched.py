"""K maps of one architecture trained at once: stacked weights, batched GEMMs (METHOD §3–4).

Why: `evaluate` trains many maps of the same architecture (three seeds of every task, space
and kind). One map's step is ~40 small GEMMs and as many elementwise passes, each paying a
dispatch of its own; here the K maps' weights are stacked along a leading model dimension,
so every GEMM of the step is one torch.bmm/baddbmm over the K maps and every elementwise
pass one kernel, and Adam is one fused kernel over all K maps' parameters.

The maths is train.fused.FusedStep's, model by model (the same objectives: plain, SCN's and
SCL's exact odd form 1.5·‖ẋ − f(x, a)‖² + ‖g(x, 0)‖², AE's 3-copy batch), and the epoch is
train.loop.train_map's, model by model: for each map its own seed (so the same initial
weights as train_map: torch.manual_seed(seed) then build_map), its own torch.Generator for
the permutations (the same mini-batches), its own normalisation, validation loss,
best-validation checkpoint, early stop (on_epoch returning False) and Lipschitz projection.
A stopped map's weights are ignored after its stop (they still train, unseen). Only rounding
differs from one-at-a-time training (test_train_batched.py holds it to the native step's
tolerance). Covered: SCN, SCL and AE, plain and "(Loss)", fp32, one process (not bf16, not
train.data_parallel, not the C++ step). The maps of one call must share kind, odd_loss, λ,
epochs, batch size, lr and the training part's size (their data may differ: each map its
own rows).

Whether it pays: bench/bench_batched_training.py (maps per hour, batched against one at a
time, same run). On the 2-core AVX2 EPYC, under the load of other work (README, Benchmarks),
it did not on one thread per run, the way `evaluate all --jobs 2 --threads 1` trains (per map
and step, two runs: SCL 1.05-1.08x, AE 0.97-1.03x, AE (Loss) 1.02-1.09x, SCN 0.57-0.66x
against its C++ step), so the evaluate scheduler does not use it (yet): the per-step GEMMs
are the same size either way, and one thread's dispatch overhead is a small part of an fp32
step there.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence

import numpy as np
import torch
from torch import Tensor, nn

from ..data.preprocess import Normalisation
from ..maps.lipschitz import lipschitz_bound, project_lipschitz_
from ..maps.losses import map_loss
from ..maps.models import AEDecoder, MapConfig, SCLDecoder, SCNDecoder, build_map
from .loop import EpochStats, TrainResult, _as_f32, _copy_state, deployed_actions
from .settings import TrainSettings

BATCHED_KINDS = ("scn", "scl", "ae")
_tanh_backward = torch.ops.aten.tanh_backward.grad_input
# Fields every map of one batched call must share (what the step and the epoch loop read).
SHARED_FIELDS = ("kind", "odd_loss", "lipschitz", "epochs", "batch_size", "lr", "loop", "precision",
                 "processes", "native", "projection_action_norm", "min_state_std")


def covers(kind: str, odd: bool, precision: str = "fp32", processes: int = 1) -> bool:
    """Whether the batched step implements this map: SCN, SCL or AE, plain or odd, fp32, one process."""
    return kind in BATCHED_KINDS and precision == "fp32" and processes == 1


class StackedParameters:
    """The parameters of K maps of one architecture in one flat tensor, parameter by parameter:
    parameter j of all K maps is one contiguous (K, *shape) block, so it is both a bmm operand
    (`stacked(j)`) and, row k, map k's own contiguous parameter (the modules' views)."""

    def __init__(self, models: Sequence[Sequence[nn.Module]]) -> None:
        per_model = [[p for m in mods for p in m.parameters()] for mods in models]
        self.K = len(per_model)
        shapes = [p.shape for p in per_model[0]]
        if any([p.shape for p in ps] != shapes for ps in per_model):
            raise ValueError("batched maps must share one architecture")
        sizes = [p.numel() for p in per_model[0]]
        total = self.K * sum(sizes)
        self.param, self.grad = torch.empty(total), torch.zeros(total)
        self._blocks: list[tuple[Tensor, Tensor]] = []
        self.index = {id(p): j for j, p in enumerate(per_model[0])}  # map 0's parameter -> j
        off = 0
        for j, (shape, n) in enumerate(zip(shapes, sizes, strict=True)):
            block = self.param[off : off + self.K * n].view(self.K, *shape)
            gblock = self.grad[off : off + self.K * n].view(self.K, *shape)
            for k, ps in enumerate(per_model):
                block[k].copy_(ps[j].data)
                ps[j].data = block[k]
            self._blocks.append((block, gblock))
            off += self.K * n
        self.per_model = per_model

    def stacked(self, p: Tensor) -> tuple[Tensor, Tensor]:
        """(weights, gradients), (K, *shape) each, of map 0's parameter p across the K maps."""
        return self._blocks[self.index[id(p)]]

    def snapshot(self, k: int) -> list[Tensor]:
        return [block[k].clone() for block, _ in self._blocks]

    def restore(self, k: int, snap: list[Tensor]) -> None:
        for (block, _), s in zip(self._blocks, snap, strict=True):
            block[k].copy_(s)

    def release(self) -> None:
        for ps in self.per_model:
            for p in ps:
                p.data = p.data.clone()


class _BatchedMLP:
    """train.fused._MLP over K maps: (K, B, in) -> (K, B, out), weights (K, out, in)."""

    def __init__(self, seq: nn.Sequential, flat: StackedParameters) -> None:
        mods = list(seq)
        self.layers = []
        for i, m in enumerate(mods):
            if isinstance(m, nn.Linear):
                tanh = i + 1 < len(mods) and isinstance(mods[i + 1], nn.Tanh)
                W, gW = flat.stacked(m.weight)
                b, gb = flat.stacked(m.bias)
                self.layers.append((W, b.unsqueeze(1), gW, gb, tanh))
            elif not isinstance(m, nn.Tanh):
                raise TypeError(f"batched step supports Linear/Tanh stacks, got {type(m).__name__}")
        self.K = flat.K
        self.out_features = self.layers[-1][0].shape[1]
        self.in_features = self.layers[0][0].shape[2]
        self._bufs: dict[int, tuple[list[Tensor], list[Tensor], list[Tensor]]] = {}

    def _buffers(self, B: int):
        bufs = self._bufs.get(B)
        if bufs is None:
            K = self.K
            acts = [torch.empty(K, B, W.shape[1]) for W, *_ in self.layers]
            pre = [torch.empty(K, B, W.shape[1]) for W, *_ in self.layers]
            gin = [torch.empty(K, B, W.shape[2]) for W, *_ in self.layers]
            bufs = self._bufs[B] = (acts, pre, gin)
        return bufs

    def forward(self, u: Tensor) -> Tensor:
        acts = self._buffers(u.shape[1])[0]
        for (W, b, _, _, tanh), out in zip(self.layers, acts, strict=True):
            torch.baddbmm(b, u, W.transpose(1, 2), out=out)
            if tanh:
                out.tanh_()
            u = out
        return u

    def backward(self, u0: Tensor, gout: Tensor, input_grad: bool) -> Tensor | None:
        """Parameter gradients into the stacked buffer; returns ∂/∂input when input_grad."""
        acts, pre, gin = self._buffers(u0.shape[1])
        for i in range(len(self.layers) - 1, -1, -1):
            W, _, gW, gb, tanh = self.layers[i]
            g = _tanh_backward(gout, acts[i], grad_input=pre[i]) if tanh else gout
            torch.bmm(g.transpose(1, 2), acts[i - 1] if i > 0 else u0, out=gW)
            torch.sum(g, 1, out=gb)
            if i == 0 and not input_grad:
                return None
            gout = torch.bmm(g, W, out=gin[i])
        return gout


class _BatchedSCL:
    """SCL decoder over K maps: f = h(x) a, h the hypernetwork reshaped to (d, n)."""

    def __init__(self, dec: SCLDecoder, flat: StackedParameters) -> None:
        self.net = _BatchedMLP(dec.net, flat)
        self.d, self.n = dec.state_dim, dec.action_dim

    def forward(self, x: Tensor, a: Tensor) -> Tensor:
        K, B, _ = x.shape
        self._M = self.net.forward(x).view(K * B, self.d, self.n)
        self._a = a
        return torch.bmm(self._M, a.reshape(K * B, self.n, 1)).view(K, B, self.d)

    def backward(self, x: Tensor, gy: Tensor) -> Tensor:
        K, B, _ = x.shape
        gM = gy.unsqueeze(3) * self._a.unsqueeze(2)  # (K, B, d, n)
        ga = torch.bmm(gy.reshape(K * B, 1, self.d), self._M).view(K, B, self.n)
        self.net.backward(x, gM.view(K, B, -1), input_grad=False)
        return ga


class _BatchedSCN:
    """SCN decoder over K maps: φ MLP, then tensor layers z <- W(x) z, each product one bmm over the
    K maps with the outer product φ⊗z (train.fused._SCN's "outer" and "g·H̄" routes, for every layer):
        s = (φ⊗z) H̄ᵀ + z Bᵀ,  ∂H = gᵀ (φ⊗z),  ∂B = gᵀ z,  G = g H̄,
        ∂φ += Σ_k z_k G_·k,  ∂z = Σ_j φ_j G_j· + g B
    """

    def __init__(self, dec: SCNDecoder, flat: StackedParameters) -> None:
        self.phi = _BatchedMLP(dec.phi, flat)
        self.layers = [(*flat.stacked(L.H), *flat.stacked(L.B)) for L in dec.layers]  # H, ∂H, B, ∂B
        self.K = flat.K

    def forward(self, x: Tensor, a: Tensor) -> Tensor:
        K, B, _ = x.shape
        phi = self._phi = self.phi.forward(x)
        self._inputs, self._outer = [], []
        z = a
        last = len(self.layers) - 1
        for i, (H, _, Bm, _) in enumerate(self.layers):
            h, w, m = H.shape[1:]
            self._inputs.append(z)
            p = (phi.unsqueeze(3) * z.unsqueeze(2)).view(K, B, w * m)
            self._outer.append(p)
            out = torch.bmm(p, H.view(K, h, w * m).transpose(1, 2))
            out.baddbmm_(z, Bm.transpose(1, 2))
            if i < last:
                out.tanh_()
            z = out
        return z

    def backward(self, x: Tensor, gy: Tensor) -> Tensor:
        """Parameter gradients; returns ∂/∂a."""
        K, B, _ = x.shape
        phi = self._phi
        w = phi.shape[2]
        gphi = torch.zeros(K * B, w, 1)
        g = gy
        for i in range(len(self.layers) - 1, -1, -1):
            H, gH, Bm, gB = self.layers[i]
            h, _, m = H.shape[1:]
            z = self._inputs[i]
            torch.bmm(g.transpose(1, 2), z, out=gB)
            torch.bmm(g.transpose(1, 2), self._outer[i], out=gH.view(K, h, w * m))
            go = torch.bmm(g, H.view(K, h, w * m)).view(K * B, w, m)
            gphi.baddbmm_(go, z.reshape(K * B, m, 1))
            gz = torch.bmm(phi.reshape(K * B, 1, w), go).view(K, B, m)
            gz.baddbmm_(g, Bm)
            g = _tanh_backward(gz, z, grad_input=torch.empty_like(gz)) if i > 0 else gz
        self.phi.backward(x, gphi.view(K, B, w), input_grad=False)
        return g


class BatchedStep:
    """One Adam step of K maps on K mini-batches (one each, same size) of FusedStep's objective.

    step(u, x, xdot): u = [x, ẋ] (K, B, 2d), x (K, B, d), ẋ (K, B, d), normalised, contiguous;
    adds each map's batch objective to loss_sum[k].
    """

    def __init__(self, models: Sequence[tuple[nn.Module, nn.Module]], lr: float, odd: bool,
                 betas=(0.9, 0.999), eps: float = 1e-8) -> None:
        dec0 = models[0][1]
        if not isinstance(dec0, SCLDecoder | AEDecoder | SCNDecoder):
            raise TypeError(f"no batched step for {type(dec0).__name__}")
        self.flat = StackedParameters(models)
        self.K = self.flat.K
        self.enc = _BatchedMLP(models[0][0].net, self.flat)
        self.ae = isinstance(dec0, AEDecoder)
        if self.ae:
            self.dec = _BatchedMLP(dec0.net, self.flat)
        else:
            self.dec = (_BatchedSCN if isinstance(dec0, SCNDecoder) else _BatchedSCL)(dec0, self.flat)
        self.d = self.enc.in_features // 2
        self.odd = odd
        self.lr, self.betas, self.eps = lr, betas, eps
        self.m, self.v = torch.zeros_like(self.flat.param), torch.zeros_like(self.flat.param)
        self.t = torch.zeros((), dtype=torch.float32)
        self.loss_sum = torch.zeros(self.K)
        self._bufs: dict[int, dict[str, Tensor]] = {}

    def _buffers(self, B: int) -> dict[str, Tensor]:
        bufs = self._bufs.get(B)
        if bufs is None:
            K, d, n = self.K, self.d, self.enc.out_features
            bufs = self._bufs[B] = {
                "enc_in": torch.zeros(K, 2 * B, 2 * d),  # [x, ẋ; x, 0]: the copy's ẋ stays 0
                "ga2": torch.empty(K, 2 * B, n),
                "dec_in": torch.zeros(K, 3 * B, d + n),  # AE: [x, a; x, −a; x, 0] (plain: the first B)
                "target3": torch.zeros(K, 3 * B, d)}
        return bufs

    @torch.no_grad()
    def step(self, u: Tensor, x: Tensor, xdot: Tensor) -> None:
        B = x.shape[1]
        if not self.odd:
            self._plain(u, x, xdot, B)
        elif self.ae:
            self._odd_ae(u, x, xdot, B)
        else:
            self._odd_exact(u, x, xdot, B)
        self.t.add_(1)
        torch._fused_adam_([self.flat.param], [self.flat.grad], [self.m], [self.v], [], [self.t], lr=self.lr,
                           beta1=self.betas[0], beta2=self.betas[1], weight_decay=0.0, eps=self.eps,
                           amsgrad=False, maximize=False)

    def _add_loss(self, t: Tensor, alpha: float) -> None:
        flat = t.reshape(self.K, -1)
        self.loss_sum.add_(torch.linalg.vecdot(flat, flat), alpha=alpha)

    def _ae_forward(self, x: Tensor, a: Tensor, B: int) -> tuple[Tensor, Tensor]:
        dec_in = self._buffers(B)["dec_in"][:, :B]
        dec_in[..., : self.d].copy_(x)
        dec_in[..., self.d :].copy_(a)
        return self.dec.forward(dec_in), dec_in

    def _plain(self, u: Tensor, x: Tensor, xdot: Tensor, B: int) -> None:
        a = self.enc.forward(u)
        if self.ae:
            y, dec_in = self._ae_forward(x, a, B)
        else:
            y = self.dec.forward(x, a)
        diff = y - xdot
        self._add_loss(diff, 0.5 / B)
        diff.mul_(1.0 / B)
        if self.ae:
            ga = self.dec.backward(dec_in, diff, input_grad=True)[..., self.d :]
        else:
            ga = self.dec.backward(x, diff)
        self.enc.backward(u, ga, input_grad=False)

    def _encode_pair(self, u: Tensor, x: Tensor, B: int) -> tuple[Tensor, Tensor, Tensor]:
        enc_in = self._buffers(B)["enc_in"]
        enc_in[:, :B].copy_(u)
        enc_in[:, B:, : self.d].copy_(x)
        a2 = self.enc.forward(enc_in)
        return enc_in, a2[:, :B], a2[:, B:]

    def _odd_exact(self, u: Tensor, x: Tensor, xdot: Tensor, B: int) -> None:
        # FusedStep._odd_exact: SCN and SCL are odd in a and zero at a = 0 by construction.
        enc_in, a, a0 = self._encode_pair(u, x, B)
        diff = self.dec.forward(x, a) - xdot
        self._add_loss(diff, 1.5 / B)
        self._add_loss(a0, 1.0 / B)
        diff.mul_(3.0 / B)
        ga2 = self._buffers(B)["ga2"]
        ga2[:, :B].copy_(self.dec.backward(x, diff))
        torch.mul(a0, 2.0 / B, out=ga2[:, B:])
        self.enc.backward(enc_in, ga2, input_grad=False)

    def _odd_ae(self, u: Tensor, x: Tensor, xdot: Tensor, B: int) -> None:
        # FusedStep._odd_ae: map_loss's batch, decoder on [x; x; x] with [a; −a; 0], targets [ẋ; −ẋ; 0].
        bufs = self._buffers(B)
        d = self.d
        enc_in, a, a0 = self._encode_pair(u, x, B)
        dec_in, target = bufs["dec_in"], bufs["target3"]
        for c in range(3):
            dec_in[:, c * B : (c + 1) * B, :d].copy_(x)
        dec_in[:, :B, d:].copy_(a)
        torch.neg(a, out=dec_in[:, B : 2 * B, d:])
        target[:, :B].copy_(xdot)
        torch.neg(xdot, out=target[:, B : 2 * B])
        diff = self.dec.forward(dec_in) - target
        self._add_loss(diff[:, :B], 0.5 / B)
        self._add_loss(diff[:, B:], 1.0 / B)
        self._add_loss(a0, 1.0 / B)
        diff[:, :B].mul_(1.0 / B)
        diff[:, B:].mul_(2.0 / B)
        g_in = self.dec.backward(dec_in, diff, input_grad=True)[..., d:]
        ga2 = bufs["ga2"]
        torch.sub(g_in[:, :B], g_in[:, B : 2 * B], out=ga2[:, :B])
        torch.mul(a0, 2.0 / B, out=ga2[:, B:])
        self.enc.backward(enc_in, ga2, input_grad=False)

    def take_loss_sums(self) -> list[float]:
        values = self.loss_sum.tolist()
        self.loss_sum.zero_()
        return values


def check_batchable(settings: Sequence[TrainSettings]) -> None:
    """ValueError unless these runs can train as one batched call."""
    if not settings:
        raise ValueError("no maps to train")
    first = settings[0]
    for s in settings[1:]:
        differ = [f for f in SHARED_FIELDS if getattr(s, f) != getattr(first, f)]
        if differ:
            raise ValueError(f"batched maps must share {', '.join(differ)}")
    if first.loop != "fast" or not covers(first.kind, first.odd_loss, first.precision, first.processes) \
            or first.native:
        raise ValueError("the batched step covers the fast fp32 loop on one process (no --native, no bf16)")


def train_maps_batched(
    settings: Sequence[TrainSettings],
    data: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]],
    map_config: MapConfig | None = None,
    on_epoch: Callable[[int, EpochStats], bool | None] | None = None,
    keep_last: bool = False,
) -> list[TrainResult]:
    """train.loop.train_map for K maps at once: settings[k] on data[k] = (x_train, ẋ_train, x_val,
    ẋ_val); the K results, as train_map returns them one at a time (up to rounding).

    on_epoch(k, stats) is called after every epoch of map k; returning False stops that map
    (the others go on). Every training part must have the same number of rows.
    """
    check_batchable(settings)
    cfg0, mcfg = settings[0], map_config or MapConfig()
    K = len(settings)
    prepared = [_prepare(s, *part) for s, part in zip(settings, data, strict=True)]
    n = prepared[0][1].shape[0]
    if any(p[1].shape[0] != n for p in prepared):
        raise ValueError("batched maps need training parts of the same size")
    if any(len(p[3]) == 0 for p in prepared) or n == 0:
        raise ValueError("training and validation splits must be non-empty")
    models, gens = [], []
    proj_m = cfg0.projection_action_norm or math.sqrt(mcfg.action_dim)
    for s in settings:  # as train_map: the seed, then the map, then the batch-order generator
        torch.manual_seed(s.seed)
        enc, dec = build_map(s.kind, mcfg)
        gens.append(torch.Generator().manual_seed(s.seed))
        if s.lipschitz is not None:
            project_lipschitz_(dec, s.lipschitz, proj_m)
        models.append((enc, dec))
    step = BatchedStep(models, cfg0.lr, cfg0.odd_loss)
    u = torch.stack([torch.cat([p[1], p[2]], dim=1) for p in prepared]).contiguous()  # (K, n, 2d)
    u_shuffled = torch.empty_like(u)
    d, bs = u.shape[2] // 2, cfg0.batch_size
    best_val, best_epoch = [math.inf] * K, [0] * K
    best_state: list[list[Tensor] | None] = [None] * K
    history: list[list[EpochStats]] = [[] for _ in range(K)]
    active, last_state = [True] * K, [None] * K
    interrupted = False
    start = time.monotonic()
    try:
        for epoch in range(1, cfg0.epochs + 1):
            for k in range(K):
                torch.index_select(u[k], 0, torch.randperm(n, generator=gens[k]), out=u_shuffled[k])
            for i in range(0, n, bs):
                ub = u_shuffled[:, i : i + bs]
                step.step(ub, ub[..., :d], ub[..., d:])
                if cfg0.lipschitz is not None:
                    for k in range(K):
                        if active[k]:
                            project_lipschitz_(models[k][1], cfg0.lipschitz, proj_m)
            losses = [v / -(-n // bs) for v in step.take_loss_sums()]
            for k in range(K):
                if active[k]:
                    active[k] = _epoch_done(k, epoch, losses[k], models[k], prepared[k], settings[k],
                                            best_val, best_epoch, best_state, history, step, start, on_epoch)
                    if not active[k] and keep_last:
                        last_state[k] = _both_states(models[k])
            if not any(active):
                break
    except KeyboardInterrupt:
        interrupted = True
    if any(b is None for b in best_state):
        step.flat.release()
        raise KeyboardInterrupt("training interrupted before the first epoch finished")
    results = []
    for k in range(K):
        if keep_last and last_state[k] is None:
            last_state[k] = _both_states(models[k])
        step.flat.restore(k, best_state[k])
    step.flat.release()
    for k in range(K):
        results.append(_result(settings[k], models[k], prepared[k], mcfg, best_epoch[k], best_val[k],
                               history[k], interrupted, last_state[k]))
    return results


def _prepare(cfg: TrainSettings, x_train, xdot_train, x_val, xdot_val):
    """train_map's normalisation: (Normalisation, x, ẋ, x_val, ẋ_val), normalised float32."""
    x_np, xdot_np = np.asarray(x_train, dtype=float), np.asarray(xdot_train, dtype=float)
    if len(x_np) == 0:
        raise ValueError("training and validation splits must be non-empty")
    norm = Normalisation.fit(x_np, xdot_np, cfg.min_state_std)
    mean, std = _as_f32(norm.state_mean), _as_f32(norm.state_std)
    return (norm, (_as_f32(x_np) - mean) / std, _as_f32(xdot_np) / norm.velocity_scale,
            (_as_f32(x_val) - mean) / std, _as_f32(xdot_val) / norm.velocity_scale)


def _both_states(model: tuple[nn.Module, nn.Module]) -> dict:
    return {"encoder": _copy_state(model[0]), "decoder": _copy_state(model[1])}


def _epoch_done(k, epoch, train_loss, model, prep, cfg, best_val, best_epoch, best_state, history, step,
                start, on_epoch) -> bool:
    """Map k's validation, checkpoint and history after an epoch; whether it trains on."""
    with torch.no_grad():
        terms = map_loss(model[0], model[1], prep[3], prep[4], cfg.odd_loss)
    val = float(terms.total)
    if val < best_val[k]:
        best_val[k], best_epoch[k] = val, epoch
        best_state[k] = step.flat.snapshot(k)
    stats = EpochStats(epoch, train_loss, val, float(terms.reconstruction), best_val[k],
                       time.monotonic() - start)
    history[k].append(stats)
    return not (on_epoch is not None and on_epoch(k, stats) is False)


def _result(cfg, model, prep, mcfg, best_epoch, best_val, history, interrupted, last_state) -> TrainResult:
    """train_map's TrainResult of map k (its best-validation weights already restored)."""
    encoder, decoder = model
    norm, x, xdot = prep[0], prep[1], prep[2]
    encoder_norm = float(encoder(x, xdot).detach().norm(dim=1).max())
    action_scale = float(deployed_actions(encoder, decoder, x, xdot).norm(dim=1).max())
    return TrainResult(settings=cfg, encoder=encoder, decoder=decoder, normalisation=norm, map_config=mcfg,
                       best_epoch=best_epoch, best_val_loss=best_val, action_scale=action_scale,
                       encoder_action_norm=encoder_norm,
                       lipschitz_bound=lipschitz_bound(decoder, encoder_norm),
                       history=history, interrupted=interrupted, last_state=last_state)


def one_at_a_time(settings: Sequence[TrainSettings], data, map_config: MapConfig | None = None,
                  ) -> list[TrainResult]:
    """The same K maps trained one after another by train.loop.train_map (what batching replaces)."""
    from .loop import train_map

    return [train_map(s, *part, map_config=map_config) for s, part in zip(settings, data, strict=True)]


__all__ = ["BATCHED_KINDS", "BatchedStep", "StackedParameters", "check_batchable", "covers", "one_at_a_time",
           "train_maps_batched"]
