"""The off-screen GL backend is chosen in a subprocess: EGL, then OSMesa; a bad one is one clear error."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

CHOOSE = """
import os, sys
from actionmap_teleop.sim.gl_backend import RenderBackendError, choose_backend
try:
    print(choose_backend(), os.environ["MUJOCO_GL"])
except RenderBackendError as err:
    print(err, file=sys.stderr)
    sys.exit(2)
"""


def _choose(**env: str) -> subprocess.CompletedProcess:
    full = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    full.update(env, PYTHONPATH=str(REPO))
    return subprocess.run([sys.executable, "-c", CHOOSE], env=full, capture_output=True, text=True,
                          timeout=180)


def test_a_working_backend_is_chosen_and_set() -> None:
    done = _choose()
    assert done.returncode == 0, done.stderr
    chosen, exported = done.stdout.split()
    assert chosen in ("egl", "osmesa") and exported == chosen


def test_a_backend_that_does_not_work_is_one_clear_error() -> None:
    done = _choose(MUJOCO_GL="nosuchgl")
    assert done.returncode == 2
    assert "cannot render: the MUJOCO_GL you set does not work" in done.stderr
    assert "MUJOCO_GL=nosuchgl" in done.stderr
