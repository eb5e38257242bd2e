"""Which reading of the method gives the paper's scale of test errors? (issue 29, item 4)

Our RoboTasks9 test MSEs (METHOD §6: log10 MSE of ẋ per stride, z-scored positions and the
quaternion as is, mean over the 7 coordinates) sit about 1.7 decades below the paper's, averaged
over the five tasks and five maps (issue 29); the EMA we used to apply explains about 0.4 of it.
This trains SCN and AE on pouring, seed 0, once per candidate reading that changes the training
data, and computes the candidates that change only the reported metric from the baseline maps:

    python bench/error_scale.py [--epochs 1000] [--out out/error_scale] [--only KEY ...]

Training is the package's (train.train_map with the settings `evaluate` uses, train.autotune's
path for one thread), the data the package's (data.robotasks9, data.preprocess.split_tuples,
eval.experiments.datasets.load_dataset for the baseline), the metric eval.experiments.suite's
reconstruction. Every finished training is stored in <out>/runs/*.json, so a rerun resumes; the
table goes to <out>/error_scale.md and stdout. Run it under `nice -n 19` on a shared machine.

The paper's figure: METHOD does not quote the paper's table, and the only figure we have is the
issue's: the paper is 1.7 decades above our committed EMA-0.2 results, averaged over the five
tasks and five maps. So the reference for a map is our committed EMA-0.2 pouring, seed-0 figure
of that map + 1.7 (the gap taken as the same for every task and map), and "log10 to paper" is
log10(MSE / reference): 0 is the paper's scale.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from cpu_info import print_header  # noqa: E402

from actionmap_teleop.data.demos import Demonstrations, dataset_fingerprint  # noqa: E402
from actionmap_teleop.data.preprocess import STRIDE, split_tuples  # noqa: E402
from actionmap_teleop.data.robotasks9 import CM_TO_M, load_poses, zscore_poses  # noqa: E402
from actionmap_teleop.eval.experiments.datasets import SPLIT_SEED, Dataset, load_dataset, robotasks_dir  # noqa: E402
from actionmap_teleop.eval.experiments.runs import VARIANTS  # noqa: E402
from actionmap_teleop.eval.experiments.suite import reconstruction  # noqa: E402
from actionmap_teleop.maps.models import MapConfig, build_map  # noqa: E402
from actionmap_teleop.train.autotune import auto_settings  # noqa: E402
from actionmap_teleop.train.loop import TrainResult, train_map  # noqa: E402
from actionmap_teleop.train.settings import TrainSettings  # noqa: E402

TASK = "pouring"
MAPS = ("scn", "ae")
SEED = 0
PAPER_GAP = 1.7  # decades: the paper above our committed EMA-0.2 results (issue 29)
REPO = Path(__file__).resolve().parents[1]
COMMITTED = REPO / "docs/results/robotasks9_pose_pouring_scoop/regression.csv"
COMMITTED_ALL = (REPO / "docs/results/robotasks9_pose/regression.csv", COMMITTED)


# ----------------------------------------------------------------------------- data


def pose_demos(robotasks: Path, units: str) -> Demonstrations:
    """Pouring in pose space with positions z-scored (METHOD §6), in cm (as published) or in m."""
    raw = load_poses(robotasks, TASK)
    if units == "zscore":
        return zscore_poses(raw)[0]
    if units == "cm":
        return raw
    if units == "m":
        trajs = []
        for t in raw.trajectories:
            t = np.array(t, dtype=float)
            t[:, :3] *= CM_TO_M
            trajs.append(t)
        return Demonstrations(tuple(trajs), raw.sample_period, None, raw.source + ", positions in m",
                              dataset_fingerprint(trajs, {"from": raw.fingerprint, "positions": "m"}))
    raise ValueError(units)


def subsampled(demos: Demonstrations, every: int) -> Demonstrations:
    """Every `every`-th sample (a lower sampling rate: the period grows by `every`)."""
    trajs = [np.array(t[::every], dtype=float) for t in demos.trajectories]
    return Demonstrations(tuple(trajs), demos.sample_period * every, None,
                          demos.source + f", every {every}th",
                          dataset_fingerprint(trajs, {"from": demos.fingerprint, "every": every}))


def dataset(robotasks: Path, *, units: str = "zscore", stride: int = STRIDE, split_by: str = "tuples",
            every: int = 1, gamma: float | None = None) -> Dataset:
    """Pouring split the METHOD way (no EMA, stride 3, 90/5/5 tuples, split seed 0) but for the change."""
    demos = pose_demos(robotasks, units)
    if every > 1:
        demos = subsampled(demos, every)
    split = split_tuples(demos, gamma=gamma, stride=stride, seed=SPLIT_SEED, split_by=split_by)
    return Dataset(f"pose:{TASK}", "pose", split, units)


# ----------------------------------------------------------------------------- candidates


@dataclass(frozen=True)
class Candidate:
    key: str
    label: str
    change: str  # what differs from the baseline
    data: Callable[[Path], Dataset] | None = None  # trains its own maps (None: metric of the baseline's)
    metric: Callable[[dict], float] | None = None  # from a baseline record (metric-only candidates)
    committed: bool = False  # the committed EMA-0.2 figures, read from the repository


def _mean(rec: dict, key: str = "per_dim") -> float:
    return float(np.mean(rec[key]))


def _scaled(rec: dict, scale: np.ndarray) -> float:
    return float(np.mean(np.asarray(rec["per_dim"]) * scale))


def _positions(rec: dict, factor: float) -> np.ndarray:
    """Per-coordinate factor on squared errors: z-scored position → std·factor, quaternion 1."""
    s = np.ones(7)
    s[:3] = (np.asarray(rec["position_std_cm"]) * factor) ** 2
    return s


CANDIDATES: tuple[Candidate, ...] = (
    Candidate("baseline", "baseline (METHOD)",
              "no EMA, z-scored positions, ẋ = x(t+3) − x(t) per stride at 60 Hz, 90/5/5 split of tuples, "
              "best-validation weights, MSE = mean over samples and the 7 coordinates",
              data=lambda d: load_dataset(f"pose:{TASK}", d)),
    Candidate("ema", "EMA γ = 0.2 (committed)",
              "the committed run: poses smoothed before the differences (read from "
              "docs/results/robotasks9_pose_pouring_scoop, not retrained)", committed=True),
    Candidate("cm-metric", "positions in cm (metric)",
              "baseline maps; position errors reported in cm per stride (z-score undone), quaternion as is",
              metric=lambda r: _scaled(r, _positions(r, 1.0))),
    Candidate("m-metric", "positions in m (metric)",
              "baseline maps; position errors reported in m per stride, quaternion as is",
              metric=lambda r: _scaled(r, _positions(r, CM_TO_M))),
    Candidate("cm", "positions in cm (trained)",
              "trained and measured on the published poses: positions in cm, not z-scored",
              data=lambda d: dataset(d, units="cm")),
    Candidate("m", "positions in m (trained)", "trained and measured with positions in m, not z-scored",
              data=lambda d: dataset(d, units="m")),
    Candidate("normalised", "normalised velocities",
              "baseline maps; MSE of ẋ / velocity_scale (the networks' units: RMS of training ẋ = 1)",
              metric=lambda r: _mean(r) / r["velocity_scale"] ** 2),
    Candidate("sum", "summed over coordinates", "baseline maps; squared error summed over the 7 coordinates, "
              "mean over samples", metric=lambda r: 7.0 * _mean(r)),
    Candidate("half-sum", "½ · summed (the training loss)", "baseline maps; ½‖ẋ − ẋ̂‖², mean over samples "
              "(the reconstruction term of the loss, in data units)", metric=lambda r: 3.5 * _mean(r)),
    Candidate("per-second", "per second, not per stride", "baseline maps; ẋ divided by stride · 1/60 s "
              "(×20: MSE ×400)", metric=lambda r: _mean(r) / (STRIDE * r["sample_period"]) ** 2),
    Candidate("split-demos", "split by demonstration", "whole demos 7/1/1 (train/val/test) instead of tuples",
              data=lambda d: dataset(d, split_by="trajectories")),
    Candidate("stride1", "stride 1", "ẋ = x(t+1) − x(t)", data=lambda d: dataset(d, stride=1)),
    Candidate("stride2", "stride 2", "ẋ = x(t+2) − x(t)", data=lambda d: dataset(d, stride=2)),
    Candidate("stride5", "stride 5", "ẋ = x(t+5) − x(t)", data=lambda d: dataset(d, stride=5)),
    Candidate("every2", "30 Hz (every 2nd sample)", "demos subsampled to 30 Hz, then stride 3",
              data=lambda d: dataset(d, every=2)),
    Candidate("every3", "20 Hz (every 3rd sample)", "demos subsampled to 20 Hz, then stride 3",
              data=lambda d: dataset(d, every=3)),
    Candidate("last", "last epoch", "baseline run; the weights after epoch N instead of the best-validation "
              "ones", metric=lambda r: _mean(r, "per_dim_last")),
)


# ----------------------------------------------------------------------------- training


def train(data: Dataset, variant: str, epochs: int) -> tuple[TrainResult, float, str]:
    """One map as `evaluate` trains it (runs.train_run's settings, one thread), keeping the last epoch."""
    v = VARIANTS[variant]
    settings = TrainSettings(kind=v.kind, epochs=epochs, seed=SEED, odd_loss=v.odd_loss)
    map_config = MapConfig(state_dim=data.dim)
    tr, val = data.split.train, data.split.val
    settings, choice = auto_settings(settings, threads=1, n_train=len(tr))
    torch.set_num_threads(choice.path.threads)
    start = time.monotonic()
    result = train_map(settings, tr.x, tr.xdot, val.x, val.xdot, map_config=map_config, keep_last=True)
    return result, time.monotonic() - start, choice.log_line


def with_weights(r: TrainResult, state: dict) -> TrainResult:
    encoder, decoder = build_map(r.kind, r.map_config)
    encoder.load_state_dict(state["encoder"])
    decoder.load_state_dict(state["decoder"])
    encoder.eval()
    decoder.eval()
    return dataclasses.replace(r, encoder=encoder, decoder=decoder)


def per_dim(r: TrainResult, data: Dataset) -> list[float]:
    """Test MSE of ẋ per coordinate (mean over the test tuples), data units."""
    t = data.split.test
    return [float(v) for v in np.mean((reconstruction(r, t.x, t.xdot) - t.xdot) ** 2, axis=0)]


def val_reconstruction(r: TrainResult, data: Dataset) -> float:
    """½‖ẋ − ẋ̂‖² on validation in the networks' units (what EpochStats.val_reconstruction holds)."""
    v = data.split.val
    err = (reconstruction(r, v.x, v.xdot) - v.xdot) / r.normalisation.velocity_scale
    return float(0.5 * np.mean(np.sum(err ** 2, axis=1)))


def run_record(data: Dataset, variant: str, epochs: int, robotasks: Path) -> dict:
    r, seconds, path = train(data, variant, epochs)
    last = with_weights(r, r.last_state)
    check = val_reconstruction(last, data)
    logged = r.history[-1].val_reconstruction
    if not math.isclose(check, logged, rel_tol=1e-3):  # the hook returned other weights than epoch N's
        raise RuntimeError(f"last-epoch weights: validation {check}, "
                           f"but epoch {len(r.history)} logged {logged}")
    std = zscore_poses(load_poses(robotasks, TASK))[1].position_std
    return {
        "variant": variant, "epochs": epochs, "seconds": round(seconds, 2), "path": path,
        "fingerprint": data.split.fingerprint, "sizes": [len(data.split.train), len(data.split.val),
                                                        len(data.split.test)],
        "best_epoch": r.best_epoch, "best_val_loss": r.best_val_loss,
        "per_dim": per_dim(r, data), "per_dim_last": per_dim(last, data),
        "velocity_scale": r.normalisation.velocity_scale, "sample_period": data.split.sample_period,
        "stride": data.split.stride, "position_std_cm": [float(v) for v in std],
        "torch": torch.__version__,
    }


# ----------------------------------------------------------------------------- table


def committed_figures() -> tuple[dict[str, float], float]:
    """Committed EMA-0.2 pouring seed-0 MSE per map, and the five-task five-map mean of log10 MSE."""
    rows = []
    for f in COMMITTED_ALL:
        with f.open() as fh:
            rows += list(csv.DictReader(fh))
    pouring = {m: float(r["mse"]) for r in rows for m in MAPS
               if r["dataset"] == f"pose:{TASK}" and r["seed"] == str(SEED) and r["map"] == VARIANTS[m].label}
    return pouring, float(np.mean([float(r["log10_mse"]) for r in rows]))


def fmt(v: float | None) -> str:
    return "–" if v is None else f"{v:.3g}"


def table(records: dict[tuple[str, str], dict], epochs: int) -> tuple[str, list[dict]]:
    committed, mean_all = committed_figures()
    paper = {m: math.log10(committed[m]) + PAPER_GAP for m in MAPS}
    rows = []
    for c in CANDIDATES:
        mse = {}
        for m in MAPS:
            if c.committed:
                mse[m] = committed[m]
            elif c.metric is not None:
                rec = records.get(("baseline", m))
                mse[m] = None if rec is None else c.metric(rec)
            else:
                rec = records.get((c.key, m))
                mse[m] = None if rec is None else _mean(rec)
        base = {m: (None if records.get(("baseline", m)) is None else _mean(records[("baseline", m)]))
                for m in MAPS}
        rows.append({
            "key": c.key, "candidate": c.label, "change": c.change,
            **{f"{m}_mse": mse[m] for m in MAPS},
            **{f"{m}_ratio": (None if mse[m] is None or base[m] is None else mse[m] / base[m]) for m in MAPS},
            **{f"{m}_to_paper": (None if mse[m] is None else math.log10(mse[m]) - paper[m]) for m in MAPS},
            **{f"{m}_seconds": (records[(c.key, m)]["seconds"] if (c.key, m) in records else None)
               for m in MAPS},
            **{f"{m}_best_epoch": (records[(c.key, m)]["best_epoch"] if (c.key, m) in records else None)
               for m in MAPS},
        })
    head = ("| candidate | what changes | SCN test MSE | AE test MSE | ratio to baseline (SCN / AE) | "
            "log10 to paper (SCN / AE) |\n| --- | --- | --- | --- | --- | --- |")
    body = []
    def pair(r: dict, k: str, f: str = "{:.3g}") -> str:
        return " / ".join("–" if r[f"{m}_{k}"] is None else f.format(r[f"{m}_{k}"]) for m in MAPS)

    for r in rows:
        body.append(f"| {r['candidate']} | {r['change']} | {fmt(r['scn_mse'])} | {fmt(r['ae_mse'])} | "
                    f"{pair(r, 'ratio')} | {pair(r, 'to_paper', '{:+.2f}')} |")
    note = (f"Pouring, pose space, seed 0, {epochs} epochs. Paper reference per map: committed EMA-0.2 "
            f"seed-0 figure + {PAPER_GAP} decades (issue 29's gap; METHOD quotes no paper figure): "
            f"SCN 10^{paper['scn']:.2f}, AE 10^{paper['ae']:.2f}. Committed five-task five-map mean "
            f"log10 MSE {mean_all:.3f}, so the paper's implied mean is {mean_all + PAPER_GAP:.2f}.")
    return note + "\n\n" + head + "\n" + "\n".join(body) + "\n", rows


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--epochs", type=int, default=1000, help="training epochs (default 1000; try 20 first)")
    p.add_argument("--out", type=Path, default=REPO / "out" / "error_scale")
    p.add_argument("--data", default=None, help="RoboTasks9 folder (default ../shared/datasets/robotasks9)")
    p.add_argument("--only", nargs="+", choices=[c.key for c in CANDIDATES if c.data is not None],
                   help="train only these candidates (the others are read from <out>/runs if there)")
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    print_header()
    robotasks = robotasks_dir(args.data)
    if robotasks is None:
        print("error_scale: no RoboTasks9 folder (--data)", file=sys.stderr)
        return 2
    runs = args.out / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    records: dict[tuple[str, str], dict] = {}
    for c in CANDIDATES:
        if c.data is None:
            continue
        data = c.data(robotasks)
        for m in MAPS:
            f = runs / f"{c.key}-{m}-e{args.epochs}.json"
            if f.is_file():
                rec = json.loads(f.read_text())
                if rec["fingerprint"] == data.split.fingerprint:
                    records[(c.key, m)] = rec
                    continue
            if args.only and c.key not in args.only:
                continue
            rec = run_record(data, m, args.epochs, robotasks)
            f.write_text(json.dumps(rec, indent=1))
            records[(c.key, m)] = rec
            print(f"{c.key:12s} {VARIANTS[m].label:4s}: test MSE {_mean(rec):.4g} (last epoch "
                  f"{_mean(rec, 'per_dim_last'):.4g}), best epoch {rec['best_epoch']}, "
                  f"{rec['seconds']:.1f} s; {rec['path']}", flush=True)
    text, rows = table(records, args.epochs)
    times = [f"- {c.key} {VARIANTS[m].label}: {records[(c.key, m)]['seconds']:.1f} s"
             for c in CANDIDATES for m in MAPS if (c.key, m) in records]
    text += "\nWall time of each training (one thread):\n" + "\n".join(times) + "\n"
    (args.out / "error_scale.md").write_text(text)
    (args.out / "error_scale.json").write_text(json.dumps(rows, indent=1))
    print("\n" + text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
