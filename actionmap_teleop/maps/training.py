"""Fit an action map on (x, ẋ) tuples: the training loop (METHOD.md §3–4).

Adam, shuffled mini-batches (one torch.randperm per epoch, no DataLoader), optional odd
regulariser, optional Lipschitz projection after every step, validation loss every
epoch, the best-validation weights kept. Deterministic for a seed (and a fixed torch
thread count). Ctrl-C (KeyboardInterrupt) ends training early and returns the best
weights so far, with `interrupted` set.

Two implementations of the same step, chosen by TrainConfig.loop:
* "fast" (default): train.fused.FusedStep, a hand-written forward/backward writing into
  one flat gradient buffer and one fused Adam kernel (several times faster; see
  bench/bench_training.py);
* "reference": the textbook loop, map_loss + loss.backward() + torch.optim.Adam, kept as
  the definition the fast loop is tested against (test/test_train_fast_loop.py).
Both draw the same permutations, so for a seed they visit the same mini-batches.
TrainConfig.matmul_precision="bf16" makes the fast loop run its large GEMMs with bf16
operands (fp32 master weights, gradients, Adam state and loss; see train.fused): faster
on CPUs with bf16 matrix units (AE/SCL most, SCN only in its encoder), the same losses up
to bf16 rounding. "fp32" (default) is the unchanged fp32 step. TrainConfig.processes > 1
splits every mini-batch of the fast loop over that many processes of one thread each
(train.data_parallel): the same step, summed in parts. TrainConfig.native runs SCN's
step and Adam in C++ (train.native, built on first use): the same maths, less time.

Data come in physical units (rad, and rad per stride for ẋ), e.g. the parts of a
data.preprocess.split_tuples TupleSplit. The networks see x_n = (x − mean)/std and
ẋ_n = ẋ / velocity_scale (data.preprocess.Normalisation, fitted on the training part; a
scale only, so oddness survives the way back); the deployed wrapper undoes it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import torch
from torch import Tensor, nn

from ..data.preprocess import MIN_STATE_STD, Normalisation
from ..robot.panda import ARM_JOINTS
from .lipschitz import lipschitz_bound, project_lipschitz_
from .losses import map_loss
from .model_file import MapMetadata
from .models import MapConfig, SCLDecoder, build_map, parameter_count

LOOPS = ("fast", "reference")
PRECISIONS = ("fp32", "bf16")  # TrainConfig.matmul_precision (train.fused.PRECISIONS)


@dataclass(frozen=True)
class TrainConfig:
    epochs: int = 1000
    batch_size: int = 256
    lr: float = 1e-3
    seed: int = 0
    odd_loss: bool = False  # the "(Loss)" variants' regulariser
    lipschitz: float | None = None  # λ: project the decoder after every step
    # M for SCN's tensor-layer projection; None: √n, the most the encoder's tanh output can reach.
    projection_action_norm: float | None = None
    min_state_std: float = MIN_STATE_STD  # a joint that barely moves in the data is not blown up
    loop: str = "fast"  # "fast" (train.fused) or "reference" (autograd + torch.optim.Adam)
    matmul_precision: str = "fp32"  # "bf16": the fast loop's large GEMMs take bf16 operands
    processes: int = 1  # > 1: the fast loop splits each mini-batch over this many processes, 1 thread each
    native: bool = False  # SCN, fp32: the fast loop's step and Adam in C++ (train.native)


@dataclass(frozen=True)
class EpochStats:
    epoch: int  # 1-based
    train_loss: float  # mean objective over the epoch's steps
    val_loss: float  # objective on the validation split
    val_reconstruction: float  # ½‖ẋ − f(x, g(x, ẋ))‖² on validation (normalised units)
    best_val_loss: float
    seconds: float  # since training started


@dataclass
class TrainResult:
    kind: str
    encoder: nn.Module  # best-validation weights
    decoder: nn.Module
    normalisation: Normalisation
    config: TrainConfig
    map_config: MapConfig
    best_epoch: int
    best_val_loss: float
    action_scale: float  # largest deployed action of the training split (see deployed_actions)
    encoder_action_norm: float  # max ‖g(x, ẋ)‖ over the training split
    lipschitz_bound: float  # L of the trained decoder for ‖a‖ <= encoder_action_norm (normalised units)
    history: list[EpochStats] = field(default_factory=list)
    interrupted: bool = False  # stopped by KeyboardInterrupt (the best weights so far are kept)

    def joystick_actions(self, x: np.ndarray, xdot: np.ndarray) -> np.ndarray:
        """The deployed-map actions for physical (x, ẋ), in joystick units (divided by action_scale)."""
        n = self.normalisation
        xn = (_as_f32(x) - _as_f32(n.state_mean)) / _as_f32(n.state_std)
        return (
            deployed_actions(self.encoder, self.decoder, xn, _as_f32(xdot) / n.velocity_scale)
            .numpy()
            .astype(np.float64)
            / self.action_scale
        )

    def metadata(
        self,
        sample_period: float,
        stride: int,
        data_fingerprint: str,
        joint_names: Sequence[str] = ARM_JOINTS,
        max_action_norm: float = 1.0,
    ) -> MapMetadata:
        """Metadata for export_map (weights hash, parameter count and version are filled there)."""
        n = self.normalisation
        c = self.config
        return MapMetadata(
            kind=self.kind,
            joint_names=list(joint_names),
            state_mean=[float(v) for v in n.state_mean],
            state_std=[float(v) for v in n.state_std],
            velocity_scale=n.velocity_scale,
            action_dim=self.map_config.action_dim,
            max_action_norm=max_action_norm,
            action_scale=self.action_scale,
            sample_period=sample_period,
            stride=stride,
            lipschitz_target=c.lipschitz,
            lipschitz_bound=self.lipschitz_bound,
            data_fingerprint=data_fingerprint,
            training={
                "epochs": c.epochs,
                "best_epoch": self.best_epoch,
                "best_val_loss": self.best_val_loss,
                "batch_size": c.batch_size,
                "lr": c.lr,
                "seed": c.seed,
                "encoder_action_norm": self.encoder_action_norm,
                "odd_loss": c.odd_loss,
            },
        )


def _as_f32(a) -> Tensor:
    return torch.as_tensor(np.asarray(a, dtype=np.float32))


def train_map(
    kind: str,
    x_train: np.ndarray,
    xdot_train: np.ndarray,
    x_val: np.ndarray,
    xdot_val: np.ndarray,
    config: TrainConfig | None = None,
    map_config: MapConfig | None = None,
    on_epoch: Callable[[EpochStats], bool | None] | None = None,
) -> TrainResult:
    """Train an encoder/decoder pair of `kind` and return the best-validation one.

    on_epoch is called after every epoch; returning False stops training early.
    """
    cfg = config or TrainConfig()
    mcfg = map_config or MapConfig()
    x_np, xdot_np = np.asarray(x_train, dtype=float), np.asarray(xdot_train, dtype=float)
    if len(x_np) == 0 or len(np.asarray(x_val)) == 0:
        raise ValueError("training and validation splits must be non-empty")
    norm = Normalisation.fit(x_np, xdot_np, cfg.min_state_std)
    mean, std = _as_f32(norm.state_mean), _as_f32(norm.state_std)
    x = (_as_f32(x_np) - mean) / std
    xdot = _as_f32(xdot_np) / norm.velocity_scale
    xv = (_as_f32(x_val) - mean) / std
    xdotv = _as_f32(xdot_val) / norm.velocity_scale

    if cfg.loop not in LOOPS:
        raise ValueError(f"unknown training loop {cfg.loop!r}; expected one of {', '.join(LOOPS)}")
    if cfg.matmul_precision not in PRECISIONS:
        raise ValueError(f"unknown matmul precision {cfg.matmul_precision!r}; expected one of "
                         f"{', '.join(PRECISIONS)}")
    if cfg.matmul_precision != "fp32" and cfg.loop != "fast":
        raise ValueError(f"matmul precision {cfg.matmul_precision!r} needs the fast loop")
    if (cfg.processes != 1 or cfg.native) and cfg.loop != "fast":
        raise ValueError("processes > 1 and the native step need the fast loop")
    from ..train.data_parallel import check_processes  # train/ builds on maps/

    check_processes(cfg.processes)
    torch.manual_seed(cfg.seed)
    encoder, decoder = build_map(kind, mcfg)
    gen = torch.Generator().manual_seed(cfg.seed)
    proj_m = cfg.projection_action_norm or math.sqrt(mcfg.action_dim)
    if cfg.lipschitz is not None:
        project_lipschitz_(decoder, cfg.lipschitz, proj_m)  # start inside the constraint set

    def project() -> None:
        if cfg.lipschitz is not None:
            project_lipschitz_(decoder, cfg.lipschitz, proj_m)

    loop = (_FastLoop if cfg.loop == "fast" else _ReferenceLoop)(encoder, decoder, x, xdot, cfg, project)
    n = x.shape[0]
    best_val, best_epoch, best_state = math.inf, 0, None
    history: list[EpochStats] = []
    interrupted = False
    start = time.monotonic()
    try:
        for epoch in range(1, cfg.epochs + 1):
            train_loss = loop.epoch(torch.randperm(n, generator=gen))
            with torch.no_grad():
                terms = map_loss(encoder, decoder, xv, xdotv, cfg.odd_loss)
            val = float(terms.total)
            if val < best_val:
                best_val, best_epoch = val, epoch
                best_state = loop.snapshot()
            stats = EpochStats(
                epoch, train_loss, val, float(terms.reconstruction), best_val, time.monotonic() - start
            )
            history.append(stats)
            if on_epoch is not None and on_epoch(stats) is False:
                break
    except KeyboardInterrupt:
        interrupted = True
    if best_state is None:
        loop.finish()
        raise KeyboardInterrupt("training interrupted before the first epoch finished")
    loop.restore(best_state)
    loop.finish()
    encoder_norm = float(encoder(x, xdot).detach().norm(dim=1).max())
    action_scale = float(deployed_actions(encoder, decoder, x, xdot).norm(dim=1).max())
    return TrainResult(
        kind=kind,
        encoder=encoder,
        decoder=decoder,
        normalisation=norm,
        config=cfg,
        map_config=mcfg,
        best_epoch=best_epoch,
        best_val_loss=best_val,
        action_scale=action_scale,
        encoder_action_norm=encoder_norm,
        lipschitz_bound=lipschitz_bound(decoder, encoder_norm),
        history=history,
        interrupted=interrupted,
    )


class _ReferenceLoop:
    """The textbook step: map_loss, loss.backward(), torch.optim.Adam, per mini-batch."""

    def __init__(self, encoder, decoder, x: Tensor, xdot: Tensor, cfg: TrainConfig, project) -> None:
        self.encoder, self.decoder, self.x, self.xdot, self.cfg, self.project = (
            encoder, decoder, x, xdot, cfg, project)
        self.opt = torch.optim.Adam([*encoder.parameters(), *decoder.parameters()], lr=cfg.lr)

    def epoch(self, perm: Tensor) -> float:
        total, steps = 0.0, 0
        for i in range(0, perm.shape[0], self.cfg.batch_size):
            idx = perm[i : i + self.cfg.batch_size]
            loss = map_loss(self.encoder, self.decoder, self.x[idx], self.xdot[idx], self.cfg.odd_loss).total
            self.opt.zero_grad(set_to_none=True)
            loss.backward()
            self.opt.step()
            self.project()
            total += loss.item()
            steps += 1
        return total / steps

    def snapshot(self):
        return _copy_state(self.encoder), _copy_state(self.decoder)

    def restore(self, state) -> None:
        self.encoder.load_state_dict(state[0])
        self.decoder.load_state_dict(state[1])

    def finish(self) -> None:
        pass


class _FastLoop:
    """The same epoch with train.fused.FusedStep on contiguous slices of a shuffled copy."""

    def __init__(self, encoder, decoder, x: Tensor, xdot: Tensor, cfg: TrainConfig, project) -> None:
        from ..train.fused import FusedStep  # train/ builds on maps/: import here, not at module load

        self.step = FusedStep(encoder, decoder, cfg.lr, cfg.odd_loss, matmul_precision=cfg.matmul_precision,
                              native=cfg.native)
        self.cfg, self.project = cfg, project
        self.u = torch.cat([x, xdot], dim=1).contiguous()  # the encoder's input [x, ẋ]
        self.u_shuffled = torch.empty_like(self.u)
        self.d = x.shape[1]
        self.parallel = None
        if cfg.processes > 1:
            from ..train.data_parallel import DataParallelStep

            self.parallel = DataParallelStep(self.step, encoder, decoder, self.u_shuffled, cfg.processes)

    def epoch(self, perm: Tensor) -> float:
        u = torch.index_select(self.u, 0, perm, out=self.u_shuffled)
        n, bs = perm.shape[0], self.cfg.batch_size
        threads = torch.get_num_threads()
        if self.parallel is not None:
            torch.set_num_threads(1)  # one core per process
        try:
            for i in range(0, n, bs):
                if self.parallel is None:
                    ub = u[i : i + bs]
                    self.step.step(ub, ub[:, : self.d], ub[:, self.d :])
                else:
                    self.parallel.step_rows(i, min(i + bs, n))
                self.project()
        finally:
            if self.parallel is not None:
                torch.set_num_threads(threads)
        losses = self.step if self.parallel is None else self.parallel
        return losses.take_loss_sum() / -(-n // bs)  # the mean over the epoch's steps

    def snapshot(self) -> Tensor:
        return self.step.flat.snapshot()

    def restore(self, state: Tensor) -> None:
        self.step.flat.restore(state)

    def finish(self) -> None:
        if self.parallel is not None:
            self.parallel.close()
        self.step.flat.release()


@torch.no_grad()
def deployed_actions(encoder: nn.Module, decoder: nn.Module, x: Tensor, xdot: Tensor) -> Tensor:
    """The actions the *deployed* decoder needs to reproduce f(x, g(x, ẋ)) (normalised units).

    AE/SCN deploy the trained decoder, so that is a = g(x, ẋ). SCL deploys Q(x) a' with
    Q the Gram–Schmidt columns of h(x) = Q R; the trained output h a = Q (R a), so the
    matching deployed action is a' = R a = Qᵀ h a, with ‖a'‖ = ‖f(x, a)‖. Taking the
    joystick range from these keeps a full deflection at demonstrated speeds for SCL too.
    """
    a = encoder(x, xdot)
    if isinstance(decoder, SCLDecoder):
        return (decoder.deployed_matrix(x).transpose(1, 2) @ decoder(x, a).unsqueeze(-1)).squeeze(-1)
    return a


def _copy_state(module: nn.Module) -> dict[str, Tensor]:
    return {k: v.detach().clone() for k, v in module.state_dict().items()}


__all__ = [
    "LOOPS",
    "PRECISIONS",
    "EpochStats",
    "TrainConfig",
    "TrainResult",
    "deployed_actions",
    "parameter_count",
    "train_map",
]
