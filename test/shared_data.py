"""Shared test helper: where the RoboTasks9 copy is, and a skip marker for when it is absent."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def shared_robotasks9() -> Path | None:
    """The shared copy of the data set: $ROBOTASKS9_DIR, else <repo>/../shared/datasets/robotasks9."""
    candidates = [os.environ.get("ROBOTASKS9_DIR"), REPO / ".." / "shared" / "datasets" / "robotasks9"]
    for c in candidates:
        if c and (Path(c) / "pouring.npy").is_file():
            return Path(c).resolve()
    return None


SHARED = shared_robotasks9()
needs_shared = pytest.mark.skipif(
    SHARED is None,
    reason="RoboTasks9 not found (set ROBOTASKS9_DIR or provide <repo>/../shared/datasets/robotasks9)",
)
