"""Simulated-study results: one CSV row per trial, a Markdown table and a bar chart.

Per interface and sub-task (picked, poured, in_bin, and `full` = all three): successes /
trials with the 95 % Wilson interval (actionmap_teleop.study.stats), and the mean time
(s from the trial's start, over the trials that did it) to each sub-task; the time to
completion is the in_bin time of full successes. No ROS here.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from actionmap_teleop.study.plots import display_name, success_bars
from actionmap_teleop.study.stats import wilson_interval
from actionmap_teleop.task.monitor import SUBTASKS

MEASURES = (*SUBTASKS, "full")
LABELS = {"picked": "picked", "poured": "poured", "in_bin": "in bin", "full": "full task"}
FIELDS = ("interface", "trial", "seed", "outcome", *SUBTASKS, "full", *(f"t_{s}" for s in SUBTASKS),
          "duration_s", "pour_fraction", "spilled_fraction", "mode_switches", "resets", "ended_by",
          "user_finished", "user_log", "bag")


def _flag(v: Any) -> str:
    return "1" if v else "0"


def _num(v: Any) -> str:
    return "" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{float(v):.3f}"


def trial_row(interface: str, trial: int, seed: int, outcome: dict[str, Any] | None, *, ended_by: str,
              progress: dict[str, Any], bag: str, elapsed_s: float) -> dict[str, str]:
    """The results.csv row of a trial; a trial without an outcome counts as no sub-task done."""
    o = outcome or {}
    sub = o.get("subtasks") or {}
    times = o.get("times") or {}
    row = {"interface": interface, "trial": str(trial), "seed": str(seed),
           "outcome": o.get("outcome", "missing")}
    for s in SUBTASKS:
        row[s] = _flag(sub.get(s))
        row[f"t_{s}"] = _num(times.get(s))
    row["full"] = _flag(all(sub.get(s) for s in SUBTASKS))
    row["duration_s"] = _num(o.get("duration", elapsed_s))
    for k in ("pour_fraction", "spilled_fraction"):
        row[k] = _num(o.get(k))
    row["mode_switches"] = str(o.get("mode_switches", ""))
    row["resets"] = str(o.get("resets", ""))
    row["ended_by"] = ended_by
    row["user_finished"] = str(progress.get("why", ""))
    row["user_log"] = "; ".join(f"{t:.1f} {what}" for t, what in progress.get("log", []))
    row["bag"] = bag
    return row


def write_rows(path: Path | str, rows: Sequence[dict[str, str]]) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS)
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in FIELDS})
    return path


def read_rows(path: Path | str) -> list[dict[str, str]]:
    with Path(path).open(newline="") as f:
        return list(csv.DictReader(f))


def summarise(rows: Sequence[dict[str, str]]) -> dict[str, dict[str, Any]]:
    """interface -> {n, counts {measure: (successes, n)}, mean_t {sub-task: s or nan}, completion_s}."""
    out: dict[str, dict[str, Any]] = {}
    for interface in dict.fromkeys(r["interface"] for r in rows):
        mine = [r for r in rows if r["interface"] == interface]
        n = len(mine)
        counts = {m: (sum(r[m] == "1" for r in mine), n) for m in MEASURES}
        mean_t = {}
        for s in SUBTASKS:
            ts = [float(r[f"t_{s}"]) for r in mine if r[s] == "1" and r[f"t_{s}"]]
            mean_t[s] = float(np.mean(ts)) if ts else math.nan
        done = [float(r["t_in_bin"]) for r in mine if r["full"] == "1" and r["t_in_bin"]]
        out[interface] = {"n": n, "counts": counts, "mean_t": mean_t,
                          "completion_s": float(np.mean(done)) if done else math.nan,
                          "completion_sd": float(np.std(done, ddof=1)) if len(done) > 1 else math.nan}
    return out


def interface_name(interface: str) -> str:
    """mode switching, SCN, SCN (Loss), ... as the paper names them."""
    base, loss = (interface[:-5], True) if interface.endswith("_loss") else (interface, False)
    return display_name(base) + (" (Loss)" if loss else "")


def _rate(s: int, n: int) -> str:
    if n == 0:
        return "–"
    lo, hi = wilson_interval(s, n)
    return f"{s}/{n} = {s / n:.0%} [{lo:.0%}, {hi:.0%}]"


def _secs(v: float, sd: float = math.nan) -> str:
    if not math.isfinite(v):
        return "–"
    return f"{v:.1f} ± {sd:.1f}" if math.isfinite(sd) else f"{v:.1f}"


def table_markdown(summary: dict[str, dict[str, Any]], note: str = "") -> str:
    head = ["interface", "trials", *(LABELS[m] for m in MEASURES), "time to completion (s)",
            *(f"t {LABELS[s]} (s)" for s in SUBTASKS)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for interface, s in summary.items():
        cells = [interface_name(interface), str(s["n"]), *(_rate(*s["counts"][m]) for m in MEASURES),
                 _secs(s["completion_s"], s["completion_sd"]), *(_secs(s["mean_t"][k]) for k in SUBTASKS)]
        lines.append("| " + " | ".join(cells) + " |")
    text = "\n".join(lines) + "\n"
    legend = ("\nSuccess rates: successes/trials = rate [95 % Wilson interval]. Times: mean seconds from the "
              "trial's start over the trials that did the sub-task; time to completion: full successes only "
              "(mean ± sd).\n")
    return text + legend + (f"\n{note}\n" if note else "")


def bar_chart(summary: dict[str, dict[str, Any]], path: Path | str, title: str) -> Path:
    counts = {i: s["counts"] for i, s in summary.items()}
    return success_bars(counts, [(m, LABELS[m]) for m in MEASURES], path, title=title)
