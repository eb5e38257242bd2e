"""`study --robot R` runs every trial's graph on that arm with its bundled maps (models/<robot>/),
and refuses a map that arm has no bundled file of before any trial starts."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

from ros_graph import next_domain_id

from actionmap_teleop.robot.profile import bundled_profile
from actionmap_teleop.ros.bag import iter_messages
from actionmap_teleop.study.layout import participant_dir

ANSWERS = {"default": {
    "tlx": dict.fromkeys(("mental", "physical", "temporal", "performance", "effort", "frustration"), 50),
    "likert": dict.fromkeys(("intuitive", "precise", "smooth", "undo", "control"), 4)}}


STUDY = "import sys; from actionmap_teleop.cli.study import main; sys.exit(main())"  # the `study` entry point


def _study(tmp_path, *args: str) -> subprocess.CompletedProcess:
    answers = tmp_path / "answers.json"
    answers.write_text(json.dumps(ANSWERS))
    cmd = [sys.executable, "-c", STUDY, "--participant", "1", "--study-dir",
           str(tmp_path / "study"), "--participant-input", str(answers), "--no-view",
           "--domain-id", str(next_domain_id()), *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=400)


def test_study_on_the_ur5_drives_the_ur5_with_its_scn_map(tmp_path):
    proc = _study(tmp_path, "--robot", "ur5", "--maps", "scn", "--no-baseline", "--training-trials", "1",
                  "--testing-trials", "0", "--trial-seconds", "15", "--joy", "sim_user")
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    root = participant_dir(tmp_path / "study", 1).root
    (row,) = list(csv.DictReader((root / "outcomes.csv").open()))
    assert row["interface"] == "scn" and row["bag"], row
    (record,) = [json.loads(p.read_text()) for p in root.rglob("trial.json")]
    assert record["robot"] == "ur5" and record["messages"] > 0
    states = [m.msg for m in iter_messages(root / row["bag"], ["/joint_states"])]
    ur5 = bundled_profile("ur5")
    assert states and tuple(states[-1].name[:ur5.n_joints]) == ur5.arm_joints
    moved = max(abs(a - b) for a, b in zip(states[-1].position, ur5.home, strict=False))
    assert moved > 0.01, "the UR5 never moved: the sim user's stick did not reach the arm"


def test_study_refuses_a_map_the_arm_has_no_bundled_file_of(tmp_path):
    proc = _study(tmp_path, "--robot", "ur5", "--maps", "scl", "--trial-seconds", "1", "--joy", "sim_user")
    assert proc.returncode == 1
    assert "no bundled map scl.pt for robot ur5" in proc.stderr and "Traceback" not in proc.stderr
    assert not participant_dir(tmp_path / "study", 1).outcomes.exists()
