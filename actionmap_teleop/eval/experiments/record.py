"""The run record, <out>/settings.json: what the results folder holds and how it was made.

One results folder is written by one `evaluate` run, resumed from its map cache as often as
needed, so the record keeps every invocation that wrote into it (`invocations`, appended):
the exact command, the commit (and whether tracked files had changes), the host and CPU,
the scheduler and its workers, the wall time, how many maps it trained and found cached,
what failed, and its status. It is rewritten (atomically) when an invocation starts, each
time a map finishes and at the end, so a killed invocation still leaves its command, its
maps and its time up to the last finished map ("status": "running" is then what it says).
The top-level keys describe the latest invocation, as before; the totals add all of them.
"""

from __future__ import annotations

import json
import platform
import subprocess
import time
from pathlib import Path

from ...jobs.atomic import atomic_write
from ...train.autotune import read_cpu

PACKAGE = Path(__file__).resolve().parents[2]


def commit(folder: Path = PACKAGE) -> dict:
    """{"commit": sha or None, "dirty": tracked files changed} of the git checkout holding `folder`."""
    def git(*args: str) -> str | None:
        try:
            done = subprocess.run(["git", "-C", str(folder), *args], capture_output=True, text=True,
                                  timeout=10)
        except (OSError, subprocess.SubprocessError):
            return None
        return done.stdout.strip() if done.returncode == 0 else None

    sha = git("rev-parse", "HEAD")
    status = git("status", "--porcelain", "--untracked-files=no") if sha else None
    return {"commit": sha, "dirty": bool(status) if sha else None}


def previous_invocations(path: Path) -> list[dict]:
    try:
        old = json.loads(path.read_text())
    except (OSError, ValueError):
        return []
    runs = old.get("invocations") if isinstance(old, dict) else None
    return runs if isinstance(runs, list) else []


class RunRecord:
    """This invocation's entry in <out>/settings.json, after the earlier invocations' entries."""

    def __init__(self, path: Path, command: str, summary: dict) -> None:
        self.path, self.summary = path, dict(summary)
        self.previous = previous_invocations(path)
        self.start = time.monotonic()
        self.this = {
            "command": command or "(Python API: eval.experiments.run_experiments)",
            "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            **commit(),
            "host": platform.node(),
            "cpu": read_cpu().describe(),
            "status": "running",
            "wall_seconds": 0.0,
            "maps_trained": 0,
        }

    def update(self, summary: dict | None = None, **fields: object) -> Path:
        """Merge `fields` into this invocation's entry (`summary` into the top level) and rewrite the file."""
        self.summary.update(summary or {})
        self.this.update(fields, wall_seconds=round(time.monotonic() - self.start, 1))
        runs = [*self.previous, self.this]
        record = {**self.summary, "invocation": self.this, "invocations": runs,
                  "wall_seconds_all_invocations": round(sum(r.get("wall_seconds", 0.0) for r in runs), 1),
                  "maps_trained_all_invocations": sum(r.get("maps_trained", 0) for r in runs)}
        self.path.parent.mkdir(parents=True, exist_ok=True)
        return atomic_write(self.path, lambda tmp: tmp.write_text(json.dumps(record, indent=1) + "\n"))
