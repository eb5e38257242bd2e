"""`analyze` (the CLI, on files as `study` writes them): no_input runs are skipped, trials ended by
the experimenter are reported apart and left out of the scores, and the completion time of full
successes gets a median [IQR] per interface and the within-subjects tests success gets."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

from pty_terminal import REPO

from actionmap_teleop.study.layout import OUTCOME_FIELDS
from actionmap_teleop.study.synthetic import generate_study

SECONDS = {"mode_switching": 150.0, "scn": 60.0, "scl": 90.0, "ae": 120.0}  # per full success, + pid


def _analyze(study: Path, out: Path) -> dict:
    done = subprocess.run([sys.executable, "-c", "from actionmap_teleop.cli.analyze import main; "
                           "raise SystemExit(main())", str(study), "--out", str(out)],
                          cwd=REPO, env={**os.environ, "PYTHONPATH": str(REPO)}, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return json.loads((out / "stats.json").read_text())


def _read(path: Path) -> list[dict[str, str]]:
    with path.open() as f:
        return list(csv.DictReader(f))


def _write(path: Path, rows: list[dict[str, str]]) -> None:
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=OUTCOME_FIELDS)
        writer.writeheader()
        writer.writerows(rows)


def _timed(path: Path, pid: int) -> None:
    """Each interface's first testing trial a full success; full successes take SECONDS + pid."""
    rows, seen = _read(path), set()
    for r in rows:
        if r["phase"] == "testing" and r["interface"] not in seen:
            seen.add(r["interface"])
            r.update(outcome="full", picked="1", poured="1", in_bin="1")
        if r["outcome"] == "full":
            r["elapsed_s"] = f"{SECONDS[r['interface']] + pid:.2f}"
    _write(path, rows)


def _not_scored(path: Path) -> str:
    """A no_input run and a trial ended by the experimenter (a full success: must not count), added
    to the first map's testing trial; that map."""
    rows = _read(path)
    first = next(r for r in rows if r["phase"] == "testing" and r["interface"] != "mode_switching")
    rows.append({**first, "outcome": "no_input", "ended_by": "no_input", "elapsed_s": "0.00"})
    rows.append({**first, "outcome": "full", "ended_by": "experimenter", "elapsed_s": "1.00"})
    _write(path, rows)
    return first["interface"]


def test_not_scored_trials_and_completion_time(tmp_path: Path) -> None:
    study = generate_study(tmp_path / "study", 12, seed=5)
    folders = sorted(study.glob("participant_*"))
    for folder in folders:
        _timed(folder / "outcomes.csv", int(folder.name.split("_")[1]))
    before = _analyze(study, tmp_path / "before")
    firsts = {folder: _not_scored(folder / "outcomes.csv") for folder in folders}
    after = _analyze(study, tmp_path / "after")

    assert after["success_pooled"] == before["success_pooled"]  # the added rows are not scored
    for interface in after["interfaces"]:
        n = sum(1 for i in firsts.values() if i == interface)
        assert after["not_scored"][interface] == {"no_input": n, "ended_by_experimenter": ["full"] * n}
        full = before["success_pooled"][interface]["full"][0]
        times = after["completion_time_s"][interface]["trials"]
        assert len(times) == full and all(SECONDS[interface] < t <= SECONDS[interface] + 12 for t in times)
    friedman = after["friedman"]["completion_time"]
    assert friedman["n"] == 12 and friedman["p"] < 0.05, friedman
    assert "completion_time" in after["wilcoxon"]  # significant: the post-hoc pairs follow, as for success
    report = (tmp_path / "after" / "report.md").read_text()
    assert "## Completion time (full successes)" in report and "## Trials not scored" in report
    assert "Of the testing trials, like every table above" in report  # the phase analyze read
    assert "completion time of full successes (s, per-participant median)" in report
