"""Fit an action map on (x, ẋ) tuples: the training loop (METHOD.md §3–4).

Adam, shuffled mini-batches (one torch.randperm per epoch, no DataLoader), optional odd
regulariser, optional Lipschitz projection after every step, validation loss every
epoch, the best-validation weights kept. Deterministic for a seed (and a fixed torch
thread or process count). Ctrl-C (KeyboardInterrupt) ends training early and returns the
best weights so far, with `interrupted` set. `train_map(settings, ...)` takes a
train.settings.TrainSettings (checked when made; the loop reads kind, odd_loss,
lipschitz, epochs, seed, batch_size, lr, loop, processes, native, projection_action_norm
and min_state_std, and ignores the pipeline's data, out, command and jacobian_steps).

The training step is written three times. THE REFERENCE IS THE DEFINITION: `_ReferenceLoop`
(below: maps.losses.map_loss, loss.backward(), torch.optim.Adam) is what a training step
is. The other two compute the same objective and the same Adam update by hand, faster;
only rounding differs, and the tests hold them to the reference:

                        reference             fused step              native step
                        _ReferenceLoop        train.fused.FusedStep   train.native, native_scn.cpp
                        loop="reference"      loop="fast" (default)   loop="fast", native=True
  maps                  AE, SCL, SCN          AE, SCL, SCN            SCN
  plain reconstruction  map_loss, autograd    by hand                 by hand, in C++
  odd "(Loss)" term     map_loss: 3 copies    SCN/SCL: exact closed   as the fused step
                        of the batch          form; AE: 3 copies
  Lipschitz projection  after every step, here (project_lipschitz_), the same for all three
  processes > 1         no                    train.data_parallel     train.data_parallel
  tested against        (the definition)      the reference:          the fused step:
                                              test_train_fast_loop    test_train_native

(the odd regulariser ‖(−ẋ) − f(x, −a)‖² + ‖f(x, 0)‖² + ‖g(x, 0)‖² is appended to the same
mini-batch, METHOD §3; SCN and SCL are odd in a and zero at a = 0 by construction, so the
fused step's 1.5·‖ẋ − f(x, a)‖² + ‖g(x, 0)‖² is that objective exactly, see train.fused.)
settings.loop picks the reference ("reference") or the fast loop ("fast", the default:
FusedStep on one flat weight buffer with one fused Adam kernel; see
bench/bench_training.py); settings.native swaps the fused step's SCN gradient and Adam for
the C++ ones; settings.processes > 1 splits every mini-batch of the fast loop over that
many processes of one thread each (the same step, its gradient summed in parts, so the
last bits differ from one process). All in fp32. Both loops draw the same permutations, so
for a seed they visit the same mini-batches. TrainSettings' own defaults are the fused step
on one process; the `train` and `evaluate` commands choose processes and native for the CPU
they run on (train.autotune), and the report records the choice. Which paths are kept, and
the figures that keep them: README, "Which path trains".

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

from ..data.preprocess import Normalisation
from ..maps.lipschitz import lipschitz_bound, project_lipschitz_
from ..maps.losses import map_loss
from ..maps.model_file import MapMetadata
from ..maps.models import MapConfig, SCLDecoder, build_map
from ..robot.profile import default_profile
from .data_parallel import DataParallelStep
from .fused import FusedStep
from .settings import TrainSettings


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
    settings: TrainSettings  # what was asked for (settings.kind: the map kind)
    encoder: nn.Module  # best-validation weights
    decoder: nn.Module
    normalisation: Normalisation
    map_config: MapConfig
    best_epoch: int
    best_val_loss: float
    action_scale: float  # largest deployed action of the training split (see deployed_actions)
    encoder_action_norm: float  # max ‖g(x, ẋ)‖ over the training split
    lipschitz_bound: float  # L of the trained decoder for ‖a‖ <= encoder_action_norm (normalised units)
    history: list[EpochStats] = field(default_factory=list)
    interrupted: bool = False  # stopped by KeyboardInterrupt (the best weights so far are kept)
    # train_map(keep_last=True): the weights after the last epoch that ran, {"encoder": state dict,
    # "decoder": state dict}; None otherwise (encoder/decoder above are always the best-validation ones)
    last_state: dict | None = None

    @property
    def kind(self) -> str:
        return self.settings.kind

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
        joint_names: Sequence[str] | None = None,
        max_action_norm: float = 1.0,
    ) -> MapMetadata:
        """Metadata for export_map (weights hash, parameter count and version are filled there);
        `joint_names` None: the default arm's (the Panda's)."""
        n = self.normalisation
        c = self.settings
        return MapMetadata(
            kind=self.kind,
            joint_names=list(default_profile().arm_joints if joint_names is None else joint_names),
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
    settings: TrainSettings,
    x_train: np.ndarray,
    xdot_train: np.ndarray,
    x_val: np.ndarray,
    xdot_val: np.ndarray,
    map_config: MapConfig | None = None,
    on_epoch: Callable[[EpochStats], bool | None] | None = None,
    keep_last: bool = False,
) -> TrainResult:
    """Train an encoder/decoder pair of `settings.kind` and return the best-validation one.

    on_epoch is called after every epoch; returning False stops training early. keep_last:
    also return the weights of the last epoch (TrainResult.last_state); training is the same.
    """
    cfg = settings
    mcfg = map_config or MapConfig()
    norm, (x, xdot), (xv, xdotv) = _normalised(cfg, x_train, xdot_train, x_val, xdot_val)
    torch.manual_seed(cfg.seed)
    encoder, decoder = build_map(cfg.kind, mcfg)
    gen = torch.Generator().manual_seed(cfg.seed)
    proj_m = cfg.projection_action_norm or math.sqrt(mcfg.action_dim)
    if cfg.lipschitz is not None:
        project_lipschitz_(decoder, cfg.lipschitz, proj_m)  # start inside the constraint set

    def project() -> None:
        if cfg.lipschitz is not None:
            project_lipschitz_(decoder, cfg.lipschitz, proj_m)

    loop = (_FastLoop if cfg.loop == "fast" else _ReferenceLoop)(encoder, decoder, x, xdot, cfg, project)
    best = _Best()
    history: list[EpochStats] = []
    interrupted = False
    try:
        _run_epochs(loop, encoder, decoder, (xv, xdotv), cfg, gen, best, history, on_epoch)
    except KeyboardInterrupt:
        interrupted = True
    if best.state is None:
        loop.finish()
        raise KeyboardInterrupt("training interrupted before the first epoch finished")
    last_state = ({"encoder": _copy_state(encoder), "decoder": _copy_state(decoder)}  # the modules' weights
                  if keep_last else None)  # are views of the loop's buffers: these are the last epoch's
    loop.restore(best.state)
    loop.finish()
    encoder_norm = float(encoder(x, xdot).detach().norm(dim=1).max())
    action_scale = float(deployed_actions(encoder, decoder, x, xdot).norm(dim=1).max())
    return TrainResult(
        settings=cfg, encoder=encoder, decoder=decoder, normalisation=norm, map_config=mcfg,
        best_epoch=best.epoch, best_val_loss=best.val, action_scale=action_scale,
        encoder_action_norm=encoder_norm, lipschitz_bound=lipschitz_bound(decoder, encoder_norm),
        history=history, interrupted=interrupted, last_state=last_state,
    )


def _normalised(cfg: TrainSettings, x_train, xdot_train, x_val, xdot_val
                ) -> tuple[Normalisation, tuple[Tensor, Tensor], tuple[Tensor, Tensor]]:
    """The normalisation fitted on the training part, and both parts normalised (float32)."""
    x_np, xdot_np = np.asarray(x_train, dtype=float), np.asarray(xdot_train, dtype=float)
    if len(x_np) == 0 or len(np.asarray(x_val)) == 0:
        raise ValueError("training and validation splits must be non-empty")
    norm = Normalisation.fit(x_np, xdot_np, cfg.min_state_std)
    mean, std = _as_f32(norm.state_mean), _as_f32(norm.state_std)
    train = ((_as_f32(x_np) - mean) / std, _as_f32(xdot_np) / norm.velocity_scale)
    val = ((_as_f32(x_val) - mean) / std, _as_f32(xdot_val) / norm.velocity_scale)
    return norm, train, val


@dataclass
class _Best:
    """The best validation so far: its loss, epoch and the loop's snapshot of the weights."""

    val: float = math.inf
    epoch: int = 0
    state: object = None


def _run_epochs(loop, encoder: nn.Module, decoder: nn.Module, val: tuple[Tensor, Tensor],
                cfg: TrainSettings, gen: torch.Generator, best: _Best, history: list[EpochStats],
                on_epoch: Callable[[EpochStats], bool | None] | None) -> None:
    """cfg.epochs epochs (fewer when on_epoch returns False), each validated; `best` and
    `history` are filled as they go, so a KeyboardInterrupt keeps what finished."""
    n = loop.n
    start = time.monotonic()
    for epoch in range(1, cfg.epochs + 1):
        train_loss = loop.epoch(torch.randperm(n, generator=gen))
        with torch.no_grad():
            terms = map_loss(encoder, decoder, val[0], val[1], cfg.odd_loss)
        value = float(terms.total)
        if value < best.val:
            best.val, best.epoch = value, epoch
            best.state = loop.snapshot()
        stats = EpochStats(epoch, train_loss, value, float(terms.reconstruction), best.val,
                           time.monotonic() - start)
        history.append(stats)
        if on_epoch is not None and on_epoch(stats) is False:
            break


class _ReferenceLoop:
    """The textbook step, the definition of a training step (module docstring): map_loss,
    loss.backward(), torch.optim.Adam, per mini-batch."""

    def __init__(self, encoder, decoder, x: Tensor, xdot: Tensor, cfg: TrainSettings, project) -> None:
        self.encoder, self.decoder, self.x, self.xdot, self.cfg, self.project = (
            encoder, decoder, x, xdot, cfg, project)
        self.n = x.shape[0]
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

    def __init__(self, encoder, decoder, x: Tensor, xdot: Tensor, cfg: TrainSettings, project) -> None:
        self.step = FusedStep(encoder, decoder, cfg.lr, cfg.odd_loss, native=cfg.native)
        self.cfg, self.project = cfg, project
        self.u = torch.cat([x, xdot], dim=1).contiguous()  # the encoder's input [x, ẋ]
        self.u_shuffled = torch.empty_like(self.u)
        self.d, self.n = x.shape[1], x.shape[0]
        self.parallel = None
        if cfg.processes > 1:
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


__all__ = ["EpochStats", "TrainResult", "deployed_actions", "train_map"]
