"""Trained maps of the experiments: what to train, the training job, and a cache in the output directory.

Training is the cost of every experiment, so each trained map is stored once under
<out>/runs/<data set>/<run>.{pt,json} and reused by every sub-command (and by a later,
resumed run). The cache is the one source of truth: a map trained anywhere (in this process,
a worker process or a Ray task on another machine, jobs.scheduler) comes back as a
`TrainedMap`, is written here as soon as it arrives (each file atomically, the JSON last) and
is read back from here. A cached run is used only when its data fingerprint, variant, seed,
epochs, λ, training-set cap and preprocessing (the EMA, also in its file name) all match;
otherwise it is trained again. The .pt file holds only state dicts we wrote ourselves and is
read with torch.load(weights_only=True).
"""

from __future__ import annotations

import dataclasses
import json
import platform
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from ...data.preprocess import Normalisation, ema_label
from ...jobs.atomic import atomic_write, remove_stale
from ...maps.models import MapConfig, build_map
from ...train.autotune import auto_settings, read_cpu
from ...train.loop import EpochStats, TrainResult, train_map
from ...train.settings import TrainSettings
from .datasets import Dataset


@dataclass(frozen=True)
class Variant:
    key: str  # CLI / file name
    label: str  # table label
    kind: str  # scn | scl | ae
    odd_loss: bool


VARIANTS: dict[str, Variant] = {
    v.key: v
    for v in (
        Variant("scl", "SCL", "scl", False),
        Variant("ae", "AE", "ae", False),
        Variant("ae-loss", "AE (Loss)", "ae", True),
        Variant("scn", "SCN", "scn", False),
        Variant("scn-loss", "SCN (Loss)", "scn", True),
    )
}


@dataclass(frozen=True)
class RunSpec:
    dataset: str
    variant: str
    seed: int
    epochs: int
    lipschitz: float | None = None
    max_train: int | None = None  # cap on training tuples (the quick run); None: all
    ema: str = "0.2"  # the data set's EMA (data.preprocess.ema_label): maps of other preprocessing never mix

    @property
    def name(self) -> str:
        lam = "none" if self.lipschitz is None else f"{self.lipschitz:g}"
        cap = "" if self.max_train is None else f"-n{self.max_train}"
        return f"{self.variant}-lam{lam}-s{self.seed}-e{self.epochs}{cap}-ema{self.ema}"

    @property
    def label(self) -> str:
        base = VARIANTS[self.variant].label
        return base if self.lipschitz is None else f"{base} λ={self.lipschitz:g}"

    def files(self, out: Path) -> tuple[Path, Path]:
        folder = out / "runs" / self.dataset.replace(":", "_")
        return folder / f"{self.name}.pt", folder / f"{self.name}.json"


@dataclass
class TrainedRun:
    spec: RunSpec
    result: TrainResult
    seconds: float  # training wall time (of the run that made the cache)


@dataclass(frozen=True)
class TrainedMap:
    """What a training job returns (picklable, no files): the cache record and the weights."""

    record: dict
    state: dict  # {"encoder": state dict, "decoder": state dict}

    @property
    def seconds(self) -> float:
        return float(self.record["seconds"])


def _training_part(spec: RunSpec, data: Dataset) -> tuple[np.ndarray, np.ndarray]:
    tr = data.split.train
    if spec.max_train is None or len(tr) <= spec.max_train:
        return tr.x, tr.xdot
    idx = np.sort(np.random.default_rng(spec.seed).choice(len(tr), spec.max_train, replace=False))
    return tr.x[idx], tr.xdot[idx]


def _record(spec: RunSpec, data: Dataset, r: TrainResult, seconds: float) -> dict:
    return {
        "spec": dataclasses.asdict(spec),
        "fingerprint": data.split.fingerprint,
        "ema": ema_label(data.ema),
        "normalisation": r.normalisation.to_dict(),
        "config": _settings_record(r.settings),
        "map_config": dataclasses.asdict(r.map_config),
        "best_epoch": r.best_epoch,
        "best_val_loss": r.best_val_loss,
        "action_scale": r.action_scale,
        "encoder_action_norm": r.encoder_action_norm,
        "lipschitz_bound": r.lipschitz_bound,
        "history": [dataclasses.asdict(h) for h in r.history],
        "seconds": seconds,
        "trained_on": {"host": platform.node(), "cpu": read_cpu().describe(),
                       "torch_threads": torch.get_num_threads()},
    }


def _settings_record(settings: TrainSettings) -> dict:
    """The loop's settings as a cache record stores them (the pipeline's data, out, command and
    jacobian_steps do not apply here; precision under its old name)."""
    rec = dataclasses.asdict(settings)
    for k in ("kind", "data", "out", "jacobian_steps", "command"):
        del rec[k]
    rec["matmul_precision"] = rec.pop("precision")
    return rec


def _settings_of(kind: str, rec: dict) -> TrainSettings:
    """_settings_record's inverse."""
    rec = dict(rec)
    rec["precision"] = rec.pop("matmul_precision")
    return TrainSettings(kind=kind, **rec)


def _plain_state(module: nn.Module) -> dict:
    """Persistent parameters and buffers only (the power-iteration vectors are not stored)."""
    return {k: v.detach().clone() for k, v in module.state_dict().items()}


def _torch_save(obj: object, path: Path) -> None:
    with path.open("wb") as f:  # a file object: the archive's inner name does not depend on the path
        torch.save(obj, f)


def save_run(spec: RunSpec, out: Path, trained: TrainedMap) -> None:
    """Into the cache, each file atomically (jobs.atomic), weights first and the JSON last: a
    JSON present means a complete run. Temporary files a killed run left are removed first,
    and so are figures computed from an earlier map of this name (they describe another map)."""
    path_pt, path_json = spec.files(out)
    path_pt.parent.mkdir(parents=True, exist_ok=True)
    remove_stale(path_pt.parent)
    for what in FIGURES:
        figures_file(spec, out, what).unlink(missing_ok=True)
    atomic_write(path_pt, lambda tmp: _torch_save(trained.state, tmp))
    atomic_write(path_json, lambda tmp: tmp.write_text(json.dumps(trained.record, indent=1)))


# Figures an experiment computes from one map, kept beside its record under runs/<set>/figures/:
# with them a table is made again from the records alone, so the weights of maps that only those
# tables read need not be kept (docs/results/README.md: what is committed).
FIGURES = ("regression", "lipschitz")


def figures_file(spec: RunSpec, out: Path, what: str) -> Path:
    path_json = spec.files(out)[1]
    return path_json.parent / "figures" / path_json.with_suffix(f".{what}.json").name


def read_figures(spec: RunSpec, out: Path, what: str, key: dict) -> dict | None:
    """The figures `what` of the cached map, or None when missing or computed under another key."""
    try:
        rec = json.loads(figures_file(spec, out, what).read_text())
    except (OSError, ValueError):
        return None
    return rec["values"] if isinstance(rec, dict) and rec.get("key") == key else None


def write_figures(spec: RunSpec, out: Path, what: str, key: dict, values: dict) -> None:
    path = figures_file(spec, out, what)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, lambda tmp: tmp.write_text(json.dumps({"key": key, "values": values}, indent=1)))


def has_weights(spec: RunSpec, out: Path) -> bool:
    return spec.files(out)[0].is_file()


def load_record(spec: RunSpec, data: Dataset, out: Path) -> dict | None:
    """The cached run's record (its JSON), or None when there is none that matches this spec and data."""
    try:
        rec = json.loads(spec.files(out)[1].read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(rec, dict) or rec.get("spec") != dataclasses.asdict(spec) \
            or rec.get("fingerprint") != data.split.fingerprint:
        return None
    return rec


def load_run(spec: RunSpec, data: Dataset, out: Path) -> TrainedRun | None:
    """The cached run, or None when there is none that matches (missing, foreign or unreadable)."""
    path_pt = spec.files(out)[0]
    rec = load_record(spec, data, out)
    if rec is None or not path_pt.is_file():
        return None
    try:
        mcfg = rec["map_config"]
        mcfg["scn_hidden"] = tuple(mcfg["scn_hidden"])
        map_config = MapConfig(**mcfg)
        settings = _settings_of(VARIANTS[spec.variant].kind, rec["config"])
        encoder, decoder = build_map(settings.kind, map_config)
        state = torch.load(path_pt, weights_only=True)
        encoder.load_state_dict(state["encoder"])
        decoder.load_state_dict(state["decoder"])
    except (OSError, ValueError, KeyError, RuntimeError, TypeError, EOFError):
        return None  # unreadable or foreign: train again
    encoder.eval()
    decoder.eval()
    result = TrainResult(
        settings=settings, encoder=encoder, decoder=decoder,
        normalisation=Normalisation.from_dict(rec["normalisation"]), map_config=map_config,
        best_epoch=rec["best_epoch"], best_val_loss=rec["best_val_loss"], action_scale=rec["action_scale"],
        encoder_action_norm=rec["encoder_action_norm"],
        lipschitz_bound=rec["lipschitz_bound"], history=[EpochStats(**h) for h in rec["history"]],
    )
    return TrainedRun(spec, result, rec["seconds"])


_LOGGED: set[tuple[str, str]] = set()


def _log_choice(spec: RunSpec, choice) -> None:
    """The training path, once per map variant and path in a process (stderr)."""
    key = (spec.variant, choice.path.name)
    if key not in _LOGGED:
        _LOGGED.add(key)
        print(f"evaluate: {VARIANTS[spec.variant].label}: {choice.log_line}", file=sys.stderr, flush=True)


def train_run(spec: RunSpec, data: Dataset, progress: Callable[[str], None] | None = None) -> TrainedMap:
    """Train one map (train.loop.train_map) on torch's current thread count: the scheduler's job.

    Reads and writes no files, so it runs the same in this process, a worker process or a Ray
    task on another machine; the caller caches what it returns (save_run). Ctrl-C is raised as
    KeyboardInterrupt (an interrupted map is never cached)."""
    v = VARIANTS[spec.variant]
    if spec.ema != ema_label(data.ema):
        raise ValueError(f"{spec.dataset} {spec.name}: the data set is preprocessed with EMA "
                         f"{ema_label(data.ema)}, the run asks for {spec.ema}")
    x, xdot = _training_part(spec, data)
    settings = TrainSettings(kind=v.kind, epochs=spec.epochs, seed=spec.seed, odd_loss=v.odd_loss,
                             lipschitz=spec.lipschitz)
    map_config = MapConfig(state_dim=data.dim)
    # The path train.autotune's rule picks for this CPU on the cores one run may use (the job's threads).
    threads = torch.get_num_threads()
    settings, choice = auto_settings(settings, threads=threads, n_train=len(x))
    _log_choice(spec, choice)
    on_epoch = None if progress is None else (lambda stats: progress(f"epoch {stats.epoch}/{spec.epochs}"))
    if settings.processes == 1:
        torch.set_num_threads(choice.path.threads)
    try:
        start = time.monotonic()
        result = train_map(settings, x, xdot, data.split.val.x, data.split.val.xdot, map_config=map_config,
                           on_epoch=on_epoch)
        seconds = time.monotonic() - start
    finally:
        torch.set_num_threads(threads)
    if getattr(result, "interrupted", False):  # Ctrl-C: not a finished run, never cached
        raise KeyboardInterrupt(f"training of {spec.dataset} {spec.name} interrupted; rerun to resume")
    state = {"encoder": _plain_state(result.encoder), "decoder": _plain_state(result.decoder)}
    return TrainedMap(_record(spec, data, result, seconds), state)
