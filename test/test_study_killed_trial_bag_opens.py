"""A trial killed by SIGKILL leaves a recording that opens: `render` draws it and the package's bag
reader reads it as it was left (no metadata.yaml: the writer never closed it); `study --resume`
sets it aside as bag.interrupted1 with a rebuilt metadata.yaml (as `ros2 bag reindex` does), so
rosbags' own Reader opens it too; the resumed session finishes and `analyze` reads the folder.
What the resumed study prints names the blind label only."""

from __future__ import annotations

import contextlib
import hashlib
import os
import re
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

from pty_terminal import REPO
from ros_graph import next_domain_id
from rosbags.rosbag2 import Reader

from actionmap_teleop.resources import model_file
from actionmap_teleop.ros.bag import iter_raw, read_joy_bag
from actionmap_teleop.sim.run_log import load_run

ANSWERS = ("default:\n  tlx: {mental: 40, physical: 30, temporal: 20, performance: 10, effort: 30,"
           " frustration: 20}\n  likert: {intuitive: 5, precise: 4, smooth: 6, undo: 5, control: 4}\n")
RECORDED = 10  # Joy and joint-state messages committed to the bag (every 0.25 s) before the kill


def _cli(module: str, *args: str, **kw) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(REPO), "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen([sys.executable, "-c", f"from actionmap_teleop.cli.{module} import main; "
                             "raise SystemExit(main())", *args], cwd=REPO, env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, **kw)


def _wait_for(proc: subprocess.Popen, text: str, timeout: float = 120.0) -> str:
    seen, end = "", time.monotonic() + timeout
    while time.monotonic() < end:
        line = proc.stdout.readline()
        if not line:
            break
        seen += line
        if text in line:
            return seen
    raise AssertionError(f"no {text!r} from the study; it printed:\n{seen}")


def _wait_until_recorded(bag: Path, timeout: float = 60.0) -> None:
    """Until the live bag holds RECORDED Joy and joint-state messages (a busy machine is slow)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        with contextlib.suppress(Exception):  # no file yet, or the writer holds a lock: look again
            counts = Counter(m.topic for m in iter_raw(bag, ["/joy", "/joint_states"]))
            if min(counts["/joy"], counts["/joint_states"]) > RECORDED:
                return
        time.sleep(0.25)


def test_a_killed_trials_bag_renders_and_reads(tmp_path: Path) -> None:
    allow = tmp_path / "allow.txt"
    allow.write_text(hashlib.sha256(model_file("ae.pt").read_bytes()).hexdigest() + "  ae.pt\n")
    answers = tmp_path / "answers.yaml"
    answers.write_text(ANSWERS)
    study = tmp_path / "study"
    argv = ["--participant", "1", "--study-dir", str(study), "--no-baseline", "--maps", "ae",
            "--training-trials", "1", "--testing-trials", "0", "--joy", "sim_user",
            "--allow-list", str(allow), "--participant-input", str(answers),
            "--domain-id", str(next_domain_id())]

    proc = _cli("study", *argv, "--trial-seconds", "60")
    try:
        _wait_for(proc, ": go!")
        _wait_until_recorded(study / "participant_01" / "trials" / "01_A" / "bag")
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.communicate(timeout=30)
    trial = study / "participant_01" / "trials" / "01_A"  # named by the blind label
    bag = trial / "bag"
    assert not (bag / "metadata.yaml").exists() and list(bag.glob("*.db3")), sorted(os.listdir(bag))

    # As it was left: the package's reader and `render` open it.
    messages = sum(1 for _ in iter_raw(bag))
    assert len(read_joy_bag(bag)) > RECORDED and sum(1 for m in iter_raw(bag, ["/joint_states"])) > RECORDED
    strip = tmp_path / "strip.png"
    done = _cli("render", str(bag), "--no-video", "--strip", str(strip), "--strip-frames", "2", "--quiet")
    out = done.communicate(timeout=300)[0]
    assert done.returncode == 0 and strip.stat().st_size > 0, out
    assert "Traceback" not in out
    assert load_run(bag).info["interface"] == "interface A"  # what render's overlay shows: the blind label

    # --resume: the killed run is set aside with its metadata rebuilt; the trial runs again.
    proc = _cli("study", *argv, "--trial-seconds", "3", "--resume")
    out = proc.communicate(timeout=300)[0]
    assert proc.returncode == 0, out
    assert "trials/01_A/bag.interrupted1" in out
    assert re.search(r"\bae\b", out, re.IGNORECASE) is None, out  # blind: the map is never named
    spare = trial / "bag.interrupted1"
    assert (spare / "metadata.yaml").is_file() and (trial / "interrupted1.json").is_file()
    with Reader(spare) as reader:  # rosbag2's own format: every reader opens it now
        assert reader.message_count == messages
        assert "/joint_states" in {c.topic for c in reader.connections}
    assert (trial / "bag" / "metadata.yaml").is_file()  # the run that finished

    analyzed = _cli("analyze", str(study), "--phase", "training", "--out", str(tmp_path / "report"))
    out = analyzed.communicate(timeout=120)[0]
    assert analyzed.returncode == 0 and (tmp_path / "report" / "report.md").is_file(), out
