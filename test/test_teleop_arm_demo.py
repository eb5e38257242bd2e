"""`teleop --robot R --map scn` does the cup task on the UR5, the UR10 and the xArm7, as `make demo`
does on the Panda: the real executable replays that arm's bundled recording (bags/demo_joy_<robot>,
a lockstep run of the simulated user with models/<robot>/scn.pt, scripts/record_demo_joy_bag.py
--robot R) open loop in lockstep through that arm's graph: it picks, pours and drops the cup in
the bin with no joint-limit stall and no refused contact.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest
from ros_graph import next_domain_id
from test_teleop_any_arm import ENV
from test_teleop_video import _teleop

ARMS = ("ur5", "ur10", "xarm7")


@pytest.mark.timeout(600)
@pytest.mark.parametrize("robot", ARMS)
def test_teleop_does_the_cup_task_on_the_arm(robot: str, tmp_path: Path) -> None:
    plot = tmp_path / "path.png"
    done = subprocess.run([_teleop(), "--robot", robot, "--map", "scn", "--plot", str(plot)], cwd=tmp_path,
                          env={**ENV, "ROS_DOMAIN_ID": str(next_domain_id())}, capture_output=True, text=True,
                          timeout=600)
    out = done.stdout
    assert done.returncode == 0, done.stderr[-3000:]
    assert f"interface: scn, driven by the bag on {robot}" in out, out
    assert re.search(r"task: full success \(.* ended by cup_in_bin\)", out), out
    for subtask in ("picked", "poured", "in bin"):
        assert f"{subtask}: yes at" in out, out
    assert "joint limit: 0.0 s (0x); collisions refused: 0.0 s (0x)" in out, out
    assert "Traceback" not in done.stderr, done.stderr[-3000:]
    assert plot.stat().st_size > 10_000
