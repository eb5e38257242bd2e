"""The experiments of the `evaluate` executable, as functions of one `Settings`.

Each experiment lists the runs (trained maps) it needs, `Lab.ensure` trains the missing
ones (cached in <out>/runs, see runs.py), and the experiment writes its tables (CSV +
Markdown) and figures (PNG) into <out>. Units:

* regression — MSE of ẋ per stride in the data set's units (pose: z-scored positions and
  the quaternion as is; joints: rad), after undoing the networks' normalisation;
* linearization, teleop-sim — the deployed map (SCL with Gram–Schmidt columns) in data
  units, actions in joystick units (‖a‖ = 1 is a full deflection, = action_scale inside);
* reversibility, lipschitz — the decoder in its own normalised units (z-scored states,
  velocity / velocity_scale) with actions of norm ≤ 1 (network units), where the bound
  L of maps.lipschitz is defined.
"""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from ...data.preprocess import EMA_AUTO, ema_label
from ...data.robotasks9 import REGRESSION_TASKS
from ...jobs import scheduler
from ...maps.lipschitz import lipschitz_bound, max_jacobian_norm, max_output_norm
from ...maps.losses import oddness_residual
from ...train.loop import TrainResult
from . import metrics, record, report
from .datasets import DatasetCache, DataSizes, ema_of
from .runs import (
    FIGURES,
    VARIANTS,
    RunSpec,
    TrainedMap,
    TrainedRun,
    has_weights,
    load_record,
    load_run,
    read_figures,
    save_run,
    train_run,
    write_figures,
)

GENERATED = ("planar", "cup")
SPACES = ("pose", "joint")  # RoboTasks9 as published, and in Panda joint space (IK)
EXPERIMENTS = ("regression", "linearization", "teleop-sim", "reversibility", "lipschitz")


@dataclass
class Settings:
    out: Path
    robotasks: Path | None  # None: generated data only
    tasks: tuple[str, ...] = REGRESSION_TASKS
    maps: tuple[str, ...] = tuple(VARIANTS)
    seeds: tuple[int, ...] = (0, 1, 2)
    epochs: int = 1000
    spaces: tuple[str, ...] = SPACES  # RoboTasks9 spaces of the regression table and the linearisation
    generated: tuple[str, ...] = GENERATED
    max_train: int | None = None
    sizes: DataSizes = field(default_factory=DataSizes)
    seed: int = 0  # of every random draw in the experiments themselves
    # reversibility (METHOD §5)
    reversibility_maps: tuple[str, ...] = ("scn", "ae-loss")
    lipschitz_targets: tuple[float, ...] = (1.0, 2.0)
    nu: float = 0.001
    durations: tuple[int, ...] = (10, 30, 100, 300, 1000, 3000)
    trajectories: int = 20
    segments: int = 10
    ascent_states: int = 32
    ascent_steps: int = 100
    # linearization
    lin_norms: tuple[float, ...] = tuple(float(v) for v in np.linspace(0.0, 1.5, 16))
    lin_directions: int = 8
    lin_states: int = 256
    # simulated user
    teleop_norms: tuple[float, ...] = (0.1, 0.25, 0.5, 0.75, 1.0)
    candidates: int = 32
    via_every: int = 30  # samples between via-points
    slack: float = 1.5  # steps per via-point = slack · via_every / stride
    final_steps: int = 30
    progress: bool = True
    # Where maps train (jobs.scheduler): ray None and jobs 1: in this process; jobs > 1: that many
    # local processes; ray "local" (a Ray started for the run, `jobs` workers) or a cluster address.
    jobs: int = 1
    torch_threads: int = 1  # of each training run
    ray: str | None = None
    ema: str = EMA_AUTO  # the data sets' EMA: "auto" (per source, METHOD §2), "none" or a γ
    # The arm of the joint-space RoboTasks9 sets: another than the Panda gets its reachable demos,
    # retargeted by IK (data sets joint@<robot>:<task>; `evaluate --robot`).
    robot: str = "panda"

    @classmethod
    def quick(cls, out: Path, robotasks: Path | None, **overrides) -> Settings:
        """Few epochs, one seed, two tasks, few trajectories: a smoke run in well under a minute."""
        base = dict(
            tasks=REGRESSION_TASKS[:2], seeds=(0,), epochs=2, max_train=512,
            sizes=DataSizes(cup_demos=2, cup_heldout=2, planar_demos=12, planar_heldout=3),
            durations=(10, 100), trajectories=4, ascent_states=8, ascent_steps=5,
            lin_norms=(0.0, 0.25, 0.5, 1.0, 1.5), lin_directions=4, lin_states=64,
            teleop_norms=(0.5, 1.0), candidates=8, via_every=90, slack=1.0, final_steps=5,
        )
        base.update(overrides)
        return cls(out=out, robotasks=robotasks, **base)

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["out"], d["robotasks"] = str(self.out), (str(self.robotasks) if self.robotasks else None)
        return d


# ----------------------------------------------------------------------------- runs


class Lab:
    """Data sets and trained maps of one `evaluate` invocation (train once, reuse).

    Maps are read from the cache (<out>/runs) or trained as jobs of jobs.scheduler (in this
    process, local processes or Ray, per the settings), each written to the cache as it
    finishes and read back from it: the same maps, whichever backend trained them."""

    def __init__(self, settings: Settings, on_map: Callable[[Lab], object] | None = None) -> None:
        self.s = settings
        self.on_map = on_map  # called once the cache is counted and after each map trained (the run record's)
        self.maps_done_at_start: int | None = None  # of maps_in_set, found done by the first prepare
        self.maps_in_set = 0
        self.data = DatasetCache(settings.robotasks, settings.sizes, settings.ema)
        self.runs: dict[RunSpec, TrainedRun] = {}
        self.served: set[RunSpec] = set()  # maps whose tables come from their records and figures alone
        self.wanted: dict[RunSpec, set[str]] = {}  # the experiments that want each map (prepare)
        self._records: dict[RunSpec, dict | None] = {}  # cached maps' records, read once (225 kB each)
        self.failed: dict[RunSpec, scheduler.Failure] = {}
        self.trained_seconds = 0.0
        self.training: set[RunSpec] = set()  # maps this invocation handed to training
        self._started = time.time()
        self.lipschitz: dict[RunSpec, dict] = {}  # lipschitz_figures, once per run
        self._backend: scheduler.Backend | None = None
        self.backend_info: dict = {"backend": "none (every map cached)"}

    def spec(self, dataset: str, variant: str, seed: int, lipschitz: float | None = None) -> RunSpec:
        return RunSpec(dataset, variant, seed, self.s.epochs, lipschitz, self.s.max_train,
                       ema_label(ema_of(dataset, self.s.ema)))

    def backend(self) -> scheduler.Backend:
        if self._backend is None:  # started on first need: a cached run starts no Ray
            self._backend = scheduler.make_backend(self.s.jobs, self.s.torch_threads, self.s.ray)
            self.backend_info = self._backend.describe()
        return self._backend

    def close(self) -> None:
        if self._backend is not None:
            self._backend.close()
            self._backend = None

    def figure_key(self, spec: RunSpec, what: str) -> dict:
        """What the figures `what` of a map depend on besides the map itself."""
        key = {"fingerprint": self.data(spec.dataset).split.fingerprint}
        if what == "lipschitz":
            key = {"ascent_states": self.s.ascent_states, "ascent_steps": self.s.ascent_steps,
                   "seed": self.s.seed, **key}
        return key

    def cached_record(self, spec: RunSpec) -> dict | None:
        """The map's record in the cache (None: none that matches), read from disk once."""
        if spec not in self._records:
            self._records[spec] = load_record(spec, self.data(spec.dataset), self.s.out)
        return self._records[spec]

    def figures(self, spec: RunSpec, what: str) -> dict | None:
        """The cached figures `what` of a cached map (None: missing, stale, or no record of the map)."""
        if self.cached_record(spec) is None:
            return None
        return read_figures(spec, self.s.out, what, self.figure_key(spec, what))

    def record(self, spec: RunSpec) -> dict:
        """The map's cache record (trained first if there is none)."""
        if self.cached_record(spec) is None:
            self[spec]  # trains it; _finished caches its record
        return self.cached_record(spec)

    def prepare(self, experiments: Iterable[str], say: bool = True) -> None:
        """Train what the experiments need and say, in one line, how much of it is done.

        A map is done when its weights are cached, or when every experiment that wants it can
        make its table from the figures cached beside its record (regression and lipschitz):
        the weights of such maps need not be kept (runs.FIGURES)."""
        wanted: dict[RunSpec, set[str]] = {}
        for e in experiments:
            for spec in plan(e, self):
                wanted.setdefault(spec, set()).add(e)
        for spec, es in wanted.items():
            self.wanted.setdefault(spec, set()).update(es)
        self._keep_figures(spec for spec in wanted if has_weights(spec, self.s.out))
        todo = [spec for spec, es in wanted.items()
                if not all(e in FIGURES and self.figures(spec, e) is not None for e in es)]
        self.served |= set(wanted) - set(todo)
        cached = sum(1 for spec in todo
                     if has_weights(spec, self.s.out) and self.cached_record(spec) is not None)
        done = len(wanted) - len(todo) + cached
        if say:
            print(f"evaluate: maps of {', '.join(dict.fromkeys(experiments))}: {done} of {len(wanted)} done, "
                  f"{len(wanted) - done} to train", file=sys.stderr)
        if self.maps_done_at_start is None:  # what this invocation resumes from, for its record
            self.maps_done_at_start, self.maps_in_set = done, len(wanted)
            if self.on_map is not None:
                self.on_map(self)
        self.ensure(todo)

    def _keep_figures(self, specs: Iterable[RunSpec]) -> None:
        """Compute and cache the FIGURES the experiments want of these maps, where missing: then
        their weights may go (cached maps of an older run, and each map as it finishes)."""
        for spec in specs:
            wants = self.wanted.get(spec, set())
            if self.cached_record(spec) is None:
                continue
            if "regression" in wants:
                regression_figures(self, spec)
            if "lipschitz" in wants:
                lipschitz_figures(self, spec)

    def ensure(self, specs: Iterable[RunSpec]) -> None:
        """Load every spec from the cache or train it; a map that failed twice goes to self.failed."""
        todo = [s for s in dict.fromkeys(specs) if s not in self.runs and s not in self.failed]
        missing = []
        for spec in todo:
            run = load_run(spec, self.data(spec.dataset), self.s.out)
            if run is None:
                missing.append(spec)
            else:
                self.runs[spec] = run
        if not missing:
            return
        by_key = {f"{spec.dataset} {spec.name}": spec for spec in missing}
        self.training.update(missing)
        jobs = [scheduler.Job(key, train_run, (spec, self.data(spec.dataset)), self.s.torch_threads, True)
                for key, spec in by_key.items()]
        backend = self.backend()
        failures = scheduler.run_jobs(
            jobs, backend, lambda job, trained: self._finished(by_key[job.key], trained),
            total=len(todo), initial=len(todo) - len(missing), progress=self.s.progress,
            desc=f"training ({backend.name}, {backend.workers} at a time)")
        self.failed.update({by_key[f.key]: f for f in failures})

    def _finished(self, spec: RunSpec, trained: TrainedMap) -> None:
        """A map just trained: into the cache at once, then read back from it."""
        save_run(spec, self.s.out, trained)
        self._records.pop(spec, None)  # a new record: read it again
        run = load_run(spec, self.data(spec.dataset), self.s.out)
        if run is None:
            raise RuntimeError(f"{spec.dataset} {spec.name}: the map just cached does not read back")
        self.runs[spec] = run
        self.trained_seconds += trained.seconds
        self._keep_figures([spec])
        if self.on_map is not None:
            self.on_map(self)

    @property
    def known_maps(self) -> int:
        """Maps of this invocation, trained, loaded or served by their records."""
        return len(self.served | set(self.runs))

    @property
    def trained_maps(self) -> int:
        """Maps this invocation trained and cached, counted from the cache: a map whose JSON (the
        last file save_run writes) landed just before an interrupt counts, though _finished was cut
        short before it read the map back."""
        return sum(1 for spec in self.training if self._cached_since_start(spec))

    def _cached_since_start(self, spec: RunSpec) -> bool:
        try:
            return spec.files(self.s.out)[1].stat().st_mtime >= self._started
        except OSError:
            return False

    def __getitem__(self, spec: RunSpec) -> TrainedRun:
        self.ensure([spec])
        if spec in self.failed:
            raise RuntimeError(f"{spec.dataset} {spec.name} failed to train: {self.failed[spec].error}")
        return self.runs[spec]


def _regression_sets(s: Settings) -> dict[str, list[str]]:
    """Data sets by table section: every task in every space of s.spaces (none without the
    RoboTasks9 folder), then the generated sets."""
    tag = {"joint": f"joint@{s.robot}"} if s.robot != "panda" else {}
    sets = {space: [f"{tag.get(space, space)}:{t}" for t in s.tasks] if s.robotasks else []
            for space in s.spaces}
    sets["generated"] = list(s.generated)
    return {k: v for k, v in sets.items() if v}


def _robotasks_sets(s: Settings) -> list[str]:
    sets = _regression_sets(s)
    return [d for space in s.spaces for d in sets.get(space, [])]


def plan(experiment: str, lab: Lab) -> list[RunSpec]:
    """The runs an experiment needs."""
    s = lab.s
    first = s.seeds[0]
    if experiment == "regression":
        return [lab.spec(d, m, seed) for ds in _regression_sets(s).values() for d in ds
                for m in s.maps for seed in s.seeds]
    if experiment == "linearization":
        return [lab.spec(d, m, first) for d in [*_robotasks_sets(s), *s.generated] for m in s.maps]
    if experiment == "teleop-sim":
        return [lab.spec(d, m, first) for d in s.generated for m in s.maps]
    if experiment == "reversibility":
        return [lab.spec(d, m, first, lam) for d in s.generated for m in s.reversibility_maps
                for lam in s.lipschitz_targets]
    if experiment == "lipschitz":
        return list(dict.fromkeys(r for e in EXPERIMENTS[:-1] for r in plan(e, lab)))
    raise ValueError(f"unknown experiment {experiment!r}; expected one of {', '.join(EXPERIMENTS)}")


# ----------------------------------------------------------------------------- helpers


def _f32(a) -> torch.Tensor:
    return torch.as_tensor(np.asarray(a, dtype=np.float32))


def _normalised(r: TrainResult, x: np.ndarray, xdot: np.ndarray | None = None):
    n = r.normalisation
    xn = (_f32(x) - _f32(n.state_mean)) / _f32(n.state_std)
    return xn if xdot is None else (xn, _f32(xdot) / n.velocity_scale)


def deployed_fn(r: TrainResult) -> metrics.MapFn:
    """The deployed map in data units: (x, joystick action) -> ẋ per stride (as model_file.DeployedMap)."""
    n = r.normalisation
    mean, std = _f32(n.state_mean), _f32(n.state_std)
    vs, scale = float(n.velocity_scale), float(r.action_scale)
    dec = r.decoder

    def f(x: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        return dec.deploy((x - mean) / std, a * scale) * vs

    return f


def _subset(n: int, k: int, seed: int) -> np.ndarray:
    return np.sort(np.random.default_rng(seed).choice(n, min(k, n), replace=False))


def _mean_se(v: np.ndarray) -> tuple[float, float]:
    v = np.asarray(v, float)
    return float(v.mean()), float(v.std(ddof=1) / math.sqrt(len(v))) if len(v) > 1 else 0.0


# ----------------------------------------------------------------------------- regression


def reconstruction(r: TrainResult, x: np.ndarray, xdot: np.ndarray) -> np.ndarray:
    """The reconstruction f(x, g(x, ẋ)) (n, d) in data units (normalisation undone)."""
    xn, xdn = _normalised(r, x, xdot)
    with torch.no_grad():
        return r.decoder(xn, r.encoder(xn, xdn)).numpy() * r.normalisation.velocity_scale


def reconstruction_mse(r: TrainResult, x: np.ndarray, xdot: np.ndarray) -> float:
    """MSE of the reconstruction f(x, g(x, ẋ)) in data units (normalisation undone)."""
    return metrics.regression_mse(reconstruction(r, x, xdot), xdot)


def regression_figures(lab: Lab, spec: RunSpec) -> dict:
    """The map's test MSE, cached beside its record (runs.FIGURES) so the table needs no weights."""
    key = lab.figure_key(spec, "regression")
    values = lab.figures(spec, "regression")
    if values is None:
        test = lab.data(spec.dataset).split.test
        values = {"test_mse": reconstruction_mse(lab[spec].result, test.x, test.xdot)}
        write_figures(spec, lab.s.out, "regression", key, values)
    return values


def run_regression(lab: Lab) -> dict:
    s = lab.s
    lab.prepare(["regression"], say=False)
    rows, sections, out = [], [], {}
    for space, sets in _regression_sets(s).items():
        body = []
        for d in sets:
            data = lab.data(d)
            cells = {}
            for m in s.maps:
                vals = []
                for seed in s.seeds:
                    spec = lab.spec(d, m, seed)
                    mse = regression_figures(lab, spec)["test_mse"]
                    rec = lab.record(spec)
                    vals.append(math.log10(mse))
                    rows.append(dict(space=space, dataset=d, ema=ema_label(data.ema), map=VARIANTS[m].label,
                                     seed=seed, mse=mse,
                                     log10_mse=math.log10(mse), best_epoch=rec["best_epoch"],
                                     train_seconds=round(float(rec["seconds"]), 2)))
                cells[m] = (float(np.mean(vals)), float(np.std(vals, ddof=1)) if len(vals) > 1 else 0.0)
            best = min(cells, key=lambda k: cells[k][0])
            body.append([d.split(":")[-1]] + [
                (f"**{c[0]:.3f} ± {c[1]:.3f}**" if m == best else f"{c[0]:.3f} ± {c[1]:.3f}")
                for m, c in cells.items()])
        units = lab.data(sets[0]).units
        emas = ", ".join(dict.fromkeys(ema_label(lab.data(d).ema) for d in sets))
        sections.append(f"## {space} space ({units}; EMA {emas})\n\n" + report.markdown_table(
            ["task", *(VARIANTS[m].label for m in s.maps)], body))
    note = (f"log10 test MSE of ẋ (per stride, data units), mean ± std over seeds {list(s.seeds)}, "
            f"{s.epochs} epochs; best per task in bold. Test = 5 % of the task's tuples (split seed 0). "
            "EMA: the γ of the smoothing before the stride-3 differences (none: the samples as published).")
    out["csv"] = report.write_csv(s.out / "regression.csv", rows)
    out["md"] = report.write_markdown(s.out / "regression.md", "Regression: log10 test MSE",
                                      [note, *sections])
    return out


# ----------------------------------------------------------------------------- linearization


def run_linearization(lab: Lab) -> dict:
    s = lab.s
    lab.prepare(["linearization"], say=False)
    sets = [*_robotasks_sets(s), *s.generated]
    rows = []
    fig, axes = report.grid(len(sets))
    top = 10.0  # the y range grows to the largest error, so no curve leaves the plot
    for ax, d in zip(axes, sets, strict=True):
        data = lab.data(d)
        x = _f32(data.split.test.x[_subset(len(data.split.test), s.lin_states, s.seed)])
        for m in s.maps:
            r = lab[lab.spec(d, m, s.seeds[0])].result
            absolute, relative = metrics.linearization_error(
                deployed_fn(r), x, s.lin_norms, r.map_config.action_dim, s.lin_directions, s.seed)
            for norm, e_abs, e_rel in zip(s.lin_norms, absolute, relative, strict=True):
                rows.append(dict(dataset=d, map=VARIANTS[m].label, action_norm=norm, error=e_abs,
                                 relative_error=e_rel))
            keep = np.asarray(s.lin_norms) > 0
            top = max(top, 2.0 * float(np.max(relative[keep], initial=0.0)))
            ax.plot(np.asarray(s.lin_norms)[keep], np.maximum(relative[keep], 1e-9), marker=".",
                    label=VARIANTS[m].label)
        ax.axvline(1.0, color="gray", linestyle=":", linewidth=1)
        ax.set(yscale="log", xlabel="‖a‖ (joystick units; 1 = full deflection)",
               ylabel="relative Taylor error", title=d)
        ax.grid(alpha=0.3)
    for ax in axes:
        ax.set_ylim(3e-10, top)
    axes[0].legend(fontsize=7)
    fig.suptitle("‖f(x,a) − f(x,0) − J_a(x,0) a‖² / ‖f(x,a) − f(x,0)‖², mean over test states "
                 "(exactly linear maps drawn at 1e-9)")
    out = {"png": report.save(fig, s.out / "linearization.png")}
    out["csv"] = report.write_csv(s.out / "linearization.csv", rows)
    body = []
    for d in sets:
        for m in s.maps:
            sel = [r for r in rows if r["dataset"] == d and r["map"] == VARIANTS[m].label]
            at = {r["action_norm"]: r for r in sel}
            full = min(at, key=lambda v: abs(v - 1.0))
            body.append([d, VARIANTS[m].label, report.fmt(at[full]["error"]),
                         report.fmt(at[full]["relative_error"]),
                         report.fmt(max(r["relative_error"] for r in sel))])
    title = "Linearization error of the first-order model"
    out["md"] = report.write_markdown(s.out / "linearization.md", title, [
        "Error of f(x, 0) + J_a(x, 0) a against the deployed map f(x, a), averaged over test states and "
        f"{s.lin_directions} random directions; ‖a‖ in joystick units (1 = full deflection). "
        "Absolute error in data units²; relative = divided by the mean ‖f(x, a) − f(x, 0)‖².",
        report.markdown_table(["data set", "map", "error at ‖a‖=1", "relative at ‖a‖=1",
                               f"max relative (‖a‖ ≤ {max(s.lin_norms):g})"], body),
        "![linearization](linearization.png)"])
    return out


# ----------------------------------------------------------------------------- simulated user


def simulated_user(r: TrainResult, demos: list[np.ndarray], norms: Iterable[float], s: Settings,
                   stride: int, linear: bool = False, path: list | None = None) -> np.ndarray:
    """Final distances (len(norms), demos) of the greedy user chasing via-points of each demo
    (with `path` a list: every step's states, metrics.greedy_user)."""
    norms = list(norms)
    f = deployed_fn(r)
    if linear:
        f = metrics.linearised(f, r.map_config.action_dim)
    vias = [metrics.via_point_schedule(d, s.via_every) for d in demos]
    v_max = max(len(v) for v in vias)
    targets = np.stack([np.concatenate([v, np.repeat(v[-1:], v_max - len(v), 0)]) for v in vias])
    nb = len(demos)
    x0 = _f32(np.stack([d[0] for d in demos])).repeat(len(norms), 1)
    tg = _f32(targets).repeat(len(norms), 1, 1)
    action_norms = torch.tensor(norms, dtype=torch.float32).repeat_interleave(nb)
    steps = max(1, math.ceil(s.slack * s.via_every / stride))
    final = metrics.greedy_user(f, x0, tg, steps, s.final_steps, action_norms, r.map_config.action_dim,
                                s.candidates, 1.0, s.seed, path=path)
    goals = _f32(np.stack([d[-1] for d in demos])).repeat(len(norms), 1)
    return (final - goals).norm(dim=1).numpy().reshape(len(norms), nb)


def run_teleop_sim(lab: Lab) -> dict:
    s = lab.s
    lab.prepare(["teleop-sim"], say=False)
    rows, body, strips = [], [], []
    results: dict[tuple[str, str, str], list[tuple[float, float]]] = {}
    for d in s.generated:
        data = lab.data(d)
        start = float(np.mean([np.linalg.norm(h[-1] - h[0]) for h in data.heldout]))
        for m in s.maps:
            r = lab[lab.spec(d, m, s.seeds[0])].result
            best = {}
            for model in ("map", "linearised"):
                dist = simulated_user(r, data.heldout, s.teleop_norms, s, data.split.stride,
                                      model == "linearised")
                stats = [_mean_se(row) for row in dist]
                results[(d, m, model)] = stats
                for norm, (mean, se) in zip(s.teleop_norms, stats, strict=True):
                    rows.append(dict(dataset=d, map=VARIANTS[m].label, model=model, action_norm=norm,
                                     final_distance=mean, se=se, demos=len(data.heldout),
                                     start_distance=start))
                i = int(np.argmin([mean for mean, _ in stats]))
                best[model] = (s.teleop_norms[i], *stats[i])
            if d in STRIP_SETS:
                strips.append((d, m, _teleop_strip(r, data, best["map"][0], s, d, m)))
            body.append([d, VARIANTS[m].label, report.fmt(start),
                         f"{best['map'][1]:.3f} ± {best['map'][2]:.3f}", f"{best['map'][0]:g}",
                         f"{best['linearised'][1]:.3f} ± {best['linearised'][2]:.3f}",
                         f"{best['linearised'][0]:g}"])
    out = {"csv": report.write_csv(s.out / "teleop_sim.csv", rows)}
    # Model comparison: distance at each map's best norm, map and linearisation side by side.
    fig, axes = report.grid(len(s.generated))
    width = 0.38
    for ax, d in zip(axes, s.generated, strict=True):
        for j, model in enumerate(("map", "linearised")):
            best = [min(results[(d, m, model)], key=lambda t: t[0]) for m in s.maps]
            ax.bar(np.arange(len(s.maps)) + (j - 0.5) * width, [b[0] for b in best], width,
                   yerr=[b[1] for b in best], capsize=3, label=model)
        ax.set_xticks(np.arange(len(s.maps)), [VARIANTS[m].label for m in s.maps], rotation=30, fontsize=8)
        ax.set(ylabel="final distance to goal (rad)", title=f"{d}: best action norm per map")
        ax.grid(alpha=0.3, axis="y")
    axes[0].legend(fontsize=8)
    out["comparison_png"] = report.save(fig, s.out / "teleop_sim_models.png")
    shown = [m for m in ("ae-loss", "scn") if m in s.maps] or list(s.maps[:2])
    fig, axes = report.grid(len(s.generated))
    for ax, d in zip(axes, s.generated, strict=True):
        for m in shown:
            for model, style in (("map", "-"), ("linearised", "--")):
                st = np.array(results[(d, m, model)])
                ax.errorbar(s.teleop_norms, st[:, 0], yerr=st[:, 1], linestyle=style, marker="o", capsize=2,
                            label=f"{VARIANTS[m].label} ({model})")
        ax.set(xlabel="action norm (joystick units)", ylabel="final distance to goal (rad)", title=d)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    out["norms_png"] = report.save(fig, s.out / "teleop_sim_norms.png")
    out["md"] = report.write_markdown(s.out / "teleop_sim.md", "Simulated teleoperation (greedy user)", [
        f"Greedy user (METHOD §6): {s.candidates} actions a ~ N(0, I) scaled to the action norm, plus the "
        f"zero action, per step; the one that brings x + f(x, a) (one stride) closest to the current "
        f"via-point is applied. Via-points every {s.via_every} samples along each held-out demo (generated "
        f"with another seed than the training demos), {math.ceil(s.slack * s.via_every / 3)} steps each, "
        f"then {s.final_steps} steps on the goal. Final joint-space distance to the demo's last state "
        f"(rad), mean ± s.e. over held-out demos, at the best of the action norms {list(s.teleop_norms)}.",
        report.markdown_table(["data set", "map", "start distance", "map: distance", "best norm",
                               "linearised: distance", "best norm"], body),
        "![models](teleop_sim_models.png)\n\n![norms](teleop_sim_norms.png)",
        _strips_section(strips, s)])
    return out


# The generated sets whose states are the Panda's 7 joint angles: their rollouts can be shown.
STRIP_SETS = ("cup",)
STRIP_FRAMES, STRIP_SIZE, STRIP_STEP_S = 5, (200, 150), 0.05


def _teleop_strip(r: TrainResult, data, norm: float, s: Settings, d: str, m: str) -> Path | str:
    """A frame strip of the greedy user's rollout through map `m` towards the first held-out
    demo's goal, at the map's best action norm: the PNG, or why there is none. Rendered by
    the `render` tool in its own process (it picks the GL backend before MuJoCo loads)."""
    from ...robot.profile import default_profile
    from ...sim.run_log import write_joint_run

    path: list = []
    simulated_user(r, data.heldout[:1], [norm], s, data.split.stride, path=path)
    q = torch.stack(path)[:, 0].numpy().astype(float)  # (steps + 1, 7)
    out = s.out / "strips" / f"teleop_sim_{d}_{m}.png"
    with tempfile.TemporaryDirectory() as tmp:
        joints = list(default_profile().arm_joints)  # the evaluated data and maps are the Panda's
        bag = write_joint_run(Path(tmp) / "rollout", joints, np.arange(len(q)) * STRIP_STEP_S, q,
                              {"interface": f"{VARIANTS[m].label} (teleop-sim)", "source": "evaluate"})
        size = "x".join(map(str, STRIP_SIZE))
        done = subprocess.run([sys.executable, "-m", "actionmap_teleop.cli.render", str(bag), "--no-video",
                               "--strip", str(out), "--strip-frames", str(STRIP_FRAMES), "--strip-size", size,
                               "--no-overlay", "--quiet"], capture_output=True, text=True)
    if done.returncode != 0:  # no GL backend here, say: the tables stand without the pictures
        return f"not rendered: {(done.stderr.strip().splitlines() or ['render failed'])[-1]}"
    return out


def _strips_section(strips: list, s: Settings) -> str:
    """The report's frame strips (or why each is missing)."""
    if not strips:
        return ""
    lines = ["Where the greedy user takes the arm with each map (data set, first held-out demo, the "
             f"map's best action norm; {STRIP_FRAMES} frames equally spaced from the start to the end of "
             "its rollout, rendered in the study scene):"]
    for d, m, strip in strips:
        shown = (f"![{VARIANTS[m].label}]({Path(strip).relative_to(s.out)})" if isinstance(strip, Path)
                 else strip)
        lines.append(f"\n**{d}, {VARIANTS[m].label}**\n\n{shown}")
    return "\n".join(lines)


# ----------------------------------------------------------------------------- Lipschitz figures


def lipschitz_figures(lab: Lab, spec: RunSpec) -> dict:
    """λ, L (‖a‖ ≤ 1), max ‖∂f/∂x‖ and M (‖a‖ = 1) by gradient ascent, E — cached beside the run."""
    if spec not in lab.lipschitz:
        values = lab.figures(spec, "lipschitz")
        if values is None:
            values = _lipschitz_of(lab, spec)
            write_figures(spec, lab.s.out, "lipschitz", lab.figure_key(spec, "lipschitz"), values)
        lab.lipschitz[spec] = values
    return lab.lipschitz[spec]


def _lipschitz_of(lab: Lab, spec: RunSpec) -> dict:
    s, r, data = lab.s, lab[spec].result, lab.data(spec.dataset)
    xt = _normalised(r, data.split.test.x)
    starts = xt[_subset(len(xt), s.ascent_states, s.seed)]
    dec = r.decoder
    n = r.map_config.action_dim
    dirs = metrics.unit_directions(16, n, s.seed)
    xs = xt.repeat_interleave(len(dirs), 0)
    return {
        "lambda": spec.lipschitz,
        "L_bound": lipschitz_bound(dec, 1.0),
        "L_jacobian": max_jacobian_norm(dec, starts, 1.0, steps=s.ascent_steps, seed=s.seed),
        "M": max_output_norm(dec, starts, 1.0, steps=s.ascent_steps, seed=s.seed, deployed=True),
        "E": oddness_residual(dec, xs, dirs.repeat(len(xt), 1)),
    }


def run_lipschitz(lab: Lab) -> dict:
    s = lab.s
    specs = plan("lipschitz", lab)
    lab.prepare(["lipschitz"], say=False)
    rows = []
    from tqdm import tqdm

    for spec in tqdm(specs, desc="lipschitz", disable=not s.progress, dynamic_ncols=True):
        v = lipschitz_figures(lab, spec)
        rows.append(dict(dataset=spec.dataset, map=VARIANTS[spec.variant].label, seed=spec.seed, **v))
    out = {"csv": report.write_csv(s.out / "lipschitz.csv", rows)}
    body = [[r["dataset"], r["map"], r["seed"], report.fmt(r["lambda"]), report.fmt(r["L_bound"]),
             report.fmt(r["L_jacobian"]), report.fmt(r["M"]), report.fmt(r["E"])] for r in rows]
    out["md"] = report.write_markdown(s.out / "lipschitz.md", "Lipschitz figures of every trained map", [
        "Decoder in normalised units. λ: per-layer target (– = unconstrained); L: the product bound of "
        "maps.lipschitz.lipschitz_bound for ‖a‖ ≤ 1; max ‖∂f/∂x‖ by gradient ascent over states and "
        f"‖a‖ ≤ 1 ({s.ascent_steps} steps from {s.ascent_states} test states; a lower estimate); M: largest "
        "‖f(x, a)‖ found by gradient ascent, ‖a‖ = 1 (deployed decoder); E: max ‖f(x, −a) + f(x, a)‖ over "
        "test states × 16 unit actions.",
        report.markdown_table(["data set", "map", "seed", "λ", "L", "max ‖∂f/∂x‖", "M", "E"], body)])
    return out


# ----------------------------------------------------------------------------- reversibility


def run_reversibility(lab: Lab) -> dict:
    s = lab.s
    specs = plan("reversibility", lab)
    lab.prepare(["reversibility"], say=False)
    rows, body = [], []
    fig, axes = report.grid(len(specs), max_cols=4)
    T = np.asarray(s.durations)
    for ax, spec in zip(axes, specs, strict=True):
        r, data = lab[spec].result, lab.data(spec.dataset)
        v = lipschitz_figures(lab, spec)
        xt = _normalised(r, data.split.test.x)
        f = r.decoder.deploy
        means, ses = [], []
        for i, steps in enumerate(s.durations):
            x0 = xt[_subset(len(xt), s.trajectories, s.seed + i)]
            acts = metrics.random_action_sequences(len(x0), steps, r.map_config.action_dim, s.segments,
                                                   s.seed + i)
            gaps = metrics.reversibility_gap(f, x0, acts, s.nu).numpy()
            mean, se = _mean_se(gaps)
            means.append(mean)
            ses.append(se)
            row = dict(dataset=spec.dataset, map=VARIANTS[spec.variant].label, lam=spec.lipschitz, T=steps,
                       gap_mean=mean, gap_se=se, gap_max=float(gaps.max()), **v)
            for name, L in (("L", v["L_bound"]), ("Ljac", v["L_jacobian"])):
                odd, with_e = metrics.reversibility_bounds(s.nu, v["M"], L, steps, v["E"])
                row[f"bound_odd_{name}"], row[f"bound_E_{name}"] = float(odd), float(with_e)
                its = float(odd) if v["E"] == 0 else float(with_e)
                row[f"under_{name}"] = row["gap_max"] <= its  # as floats: a float32 gap would cast its to inf
            rows.append(row)
        ax.errorbar(T, np.maximum(means, 1e-16), yerr=ses, marker="o", color="k", label="measured gap")
        for name, L, color in (("L", v["L_bound"], "C0"), ("Ljac", v["L_jacobian"], "C1")):
            odd, with_e = metrics.reversibility_bounds(s.nu, v["M"], L, T, v["E"])
            ax.plot(T, odd, color=color, label=f"νM(e^{{TLν}}−1), L={'bound' if name == 'L' else 'max Jac'}")
            if v["E"] > 0:
                ax.plot(T, with_e, color=color, linestyle="--", label=f"(νM+E/L)(e^{{TLν}}−1), {name}")
        ax.set(xscale="log", yscale="log", xlabel="T (steps)", ylabel="‖x(0) − x(2T)‖ (normalised)",
               title=f"{spec.dataset}: {spec.label}")
        ax.set_ylim(1e-12, 1e3)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6)
    for row in rows:
        body.append([row["dataset"], row["map"], report.fmt(row["lam"]), row["T"],
                     f"{report.fmt(row['gap_mean'])} ± {report.fmt(row['gap_se'])}",
                     report.fmt(row["gap_max"]),
                     report.fmt(row["bound_odd_L"]), report.fmt(row["bound_E_L"]),
                     report.fmt(row["bound_odd_Ljac"]), report.fmt(row["bound_E_Ljac"]),
                     report.fmt(row["under_L"]), report.fmt(row["under_Ljac"])])
    out = {"csv": report.write_csv(s.out / "reversibility.csv", rows),
           "png": report.save(fig, s.out / "reversibility.png")}
    out["md"] = report.write_markdown(s.out / "reversibility.md", "Soft reversibility", [
        f"Random unit actions (a new direction in each of {s.segments} equal parts), ν = {s.nu}, played "
        f"for T steps and undone (a(T+k) = −a(T−1−k)); {s.trajectories} trajectories per T from random "
        "test states; "
        "decoder in normalised units. Bounds with L = the product bound and with L = the largest Jacobian "
        "norm found by gradient ascent; M by gradient ascent on ‖f‖ with ‖a‖ = 1; E the oddness residual "
        "(see lipschitz.md). 'under' compares the largest measured gap with its bound (the odd bound when "
        "E = 0, else the one with E).",
        report.markdown_table(["data set", "map", "λ", "T", "gap (mean ± s.e.)", "max gap", "νM(e^{TLν}−1)",
                               "(νM+E/L)(…)", "same, L = max Jac", "(…), L = max Jac", "under (L)",
                               "under (max Jac)"], body),
        "![reversibility](reversibility.png)"])
    return out


# ----------------------------------------------------------------------------- all


RUNNERS: dict[str, Callable[[Lab], dict]] = {
    "regression": run_regression,
    "linearization": run_linearization,
    "teleop-sim": run_teleop_sim,
    "reversibility": run_reversibility,
    "lipschitz": run_lipschitz,
}


@dataclass
class Outcome:
    files: dict[str, dict]  # experiment -> its files
    failed: list[scheduler.Failure]  # maps that did not train (after a retry)
    skipped: list[str]  # experiments left out because a map they need failed
    record: Path  # the run record (settings.json)


def ema_by_data_set(s: Settings) -> dict[str, str]:
    """The EMA each data set of the run is preprocessed with ('none' or the γ), as the
    map files and table headings name it: RoboTasks9 as published, the generated sets smoothed."""
    return {d: ema_label(ema_of(d, s.ema)) for ds in _regression_sets(s).values() for d in ds}


def run_experiments(settings: Settings, experiments: Iterable[str] = EXPERIMENTS,
                    command: str = "") -> Outcome:
    """Run the named experiments (training every map first, once) and keep the run record
    (settings.json, record.RunRecord); an experiment whose maps did not all train is skipped."""
    experiments = list(experiments)
    settings.out.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(settings.seed)
    run = record.RunRecord(settings.out / "settings.json", command,
                           {"settings": settings.to_dict(), "experiments": experiments,
                            "ema_by_data_set": ema_by_data_set(settings)})
    lab = Lab(settings, on_map=lambda lab: run.update(maps_in_set=lab.maps_in_set,
                                                      maps_done_at_start=lab.maps_done_at_start,
                                                      maps_trained=lab.trained_maps,
                                                      scheduler=lab.backend_info))
    run.update()
    try:
        lab.prepare(experiments)
    except KeyboardInterrupt:
        run.update(status="interrupted", scheduler=lab.backend_info, maps_trained=lab.trained_maps)
        raise
    except Exception as err:
        run.update(status=f"error: {scheduler.describe_error(err)}", scheduler=lab.backend_info,
                   maps_trained=lab.trained_maps)
        raise
    finally:
        lab.close()
    skipped = [e for e in experiments if any(spec in lab.failed for spec in plan(e, lab))]
    files = {e: RUNNERS[e](lab) for e in experiments if e not in skipped}
    summary = {"wall_seconds": round(time.monotonic() - run.start, 1),
               "training_seconds_this_invocation": round(lab.trained_seconds, 1),
               "training_processes": lab.backend_info.get("workers", settings.jobs),
               "runs": lab.known_maps, "torch_threads": torch.get_num_threads()}
    path = run.update(summary, status="failed" if lab.failed else "finished", scheduler=lab.backend_info,
                      maps_trained=lab.trained_maps, maps_cached=lab.known_maps - lab.trained_maps,
                      failed=[dataclasses.asdict(f) for f in lab.failed.values()],
                      experiments_skipped=skipped)
    return Outcome(files, list(lab.failed.values()), skipped, path)
