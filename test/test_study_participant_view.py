"""The participant view for real: `study --view` under Xvfb shows the arm, the blind label and the
time left in a window of its own process, and what it costs the control loop.

Starts `Xvfb :N`, runs the `study` CLI with the simulated participant (one 14 s trial of a
learned map) twice in the same test: with `--no-view`, then with `--view`; during the second
trial, once its clock runs, it takes screenshots of the root window with `xwd` until one shows
the arm (the one large white blob, test_viewer_xvfb's measure) on the table. The label and the time left are
text in the window's top corners; the view's log names the label it shows and never the map.
The sim's late control cycles at 100 Hz (its status, as recorded in the trial's bag: cycles
and late_cycles during the trial) are recorded for both runs with record_property, and the
view's own frame rate (view.log); timing is only bounded loosely (a shared 2-core machine).
The screenshot is kept as view.png in the test's folder (and where STUDY_VIEW_PNG says).
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from test_viewer_xvfb import ARM_BLOB_PX, _free_display, _stop, arm_blob, read_xwd, table_pixels

from actionmap_teleop.ros.bag import iter_messages
from actionmap_teleop.study.layout import participant_dir

REPO = Path(__file__).resolve().parents[1]
STUDY = "from actionmap_teleop.cli.study import main; raise SystemExit(main())"
TRIAL_S = 14.0
RUNNING = f"00:{int(TRIAL_S) - 5:02d} left"  # the countdown's second line (every 5 s): the clock runs
VIEW_W, VIEW_H = 960, 540  # config/participant_view.yaml's size: the window at the screen's top left
MAP = "ae"
ANSWERS = """default:
  tlx: {mental: 50, physical: 50, temporal: 50, performance: 50, effort: 50, frustration: 50}
  likert: {intuitive: 4, precise: 4, smooth: 4, undo: 4, control: 4}
"""


def _xvfb(tmp_path: Path) -> tuple[subprocess.Popen, int]:
    display = _free_display()
    xvfb = subprocess.Popen(["Xvfb", f":{display}", "-screen", "0", "1280x720x24", "-nolisten", "tcp"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 10
    while not Path(f"/tmp/.X11-unix/X{display}").exists():
        assert xvfb.poll() is None, "Xvfb exited at start"
        assert time.monotonic() < deadline, "Xvfb did not open its socket"
        time.sleep(0.1)
    return xvfb, display


def _screenshot(display: int) -> np.ndarray:
    shot = subprocess.run(["xwd", "-root", "-silent", "-display", f":{display}"], capture_output=True,
                          timeout=30)
    assert shot.returncode == 0, shot.stderr.decode()
    return read_xwd(shot.stdout)


def _run_study(tmp_path: Path, name: str, display: int, view: bool) -> tuple[str, np.ndarray | None]:
    """One participant, one trial; with the view: the screenshot that shows the arm best."""
    answers = tmp_path / "answers.yaml"
    answers.write_text(ANSWERS)
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    env.update(DISPLAY=f":{display}", PYTHONPATH=str(REPO), PYTHONUNBUFFERED="1")
    out = (tmp_path / f"{name}.out").open("w")
    proc = subprocess.Popen(
        [sys.executable, "-c", STUDY, "--participant", "1", "--study-dir", str(tmp_path / name),
         "--joy", "sim_user", "--maps", MAP, "--no-baseline", "--training-trials", "1",
         "--testing-trials", "0", "--trial-seconds", f"{TRIAL_S:g}", "--participant-input", str(answers),
         "--view" if view else "--no-view"],
        env=env, cwd=REPO, stdout=out, stderr=subprocess.STDOUT)
    best, image = (False, -1), None
    try:
        deadline = time.monotonic() + 240
        while proc.poll() is None and time.monotonic() < deadline:
            time.sleep(1.0)
            text = (tmp_path / f"{name}.out").read_text()
            running = RUNNING in text and "time's up" not in text  # the clock runs, the arm moves
            if view and running and best < (True, ARM_BLOB_PX):
                shot = _screenshot(display)
                score = _shot_score(shot)
                if score > best:
                    best, image = score, shot
        assert proc.poll() is not None, "study did not finish in 240 s"
    finally:
        _stop(proc)
    text = (tmp_path / f"{name}.out").read_text()
    assert proc.returncode == 0, text[-3000:]
    assert "Traceback" not in text, text[-3000:]
    return text, image


def _shot_score(shot: np.ndarray) -> tuple[bool, int]:
    """(the time left is drawn, the arm's blob): a frame from before the study's first view
    message shows the waiting text and no time (the view, at SCHED_IDLE, can lag on a busy machine)."""
    window = shot[:VIEW_H, :VIEW_W]
    return _time_left_drawn(window), arm_blob(window)


def _time_left_drawn(window: np.ndarray) -> bool:
    return _bright_text(window[:60, -240:]) > 50  # the top right corner


def _late_cycles(study_dir: Path) -> tuple[int, int]:
    """(cycles, late cycles) of the sim during the trial, from its status as the bag recorded it."""
    bag = next(participant_dir(study_dir, 1).root.glob("trials/*/bag"))
    counts = []
    for m in iter_messages(bag, ["/sim_robot/status"]):
        values = {kv.key: kv.value for kv in m.msg.values}
        if "cycles" in values:
            counts.append((int(values["cycles"]), int(values["late_cycles"])))
    assert len(counts) >= 2, f"no sim status with cycle counts in {bag}"
    (c0, l0), (c1, l1) = counts[0], counts[-1]
    return c1 - c0, l1 - l0


def _bright_text(region: np.ndarray) -> int:
    """Pixels of white text (MuJoCo's overlay font is pure white)."""
    return int((region.min(axis=2) > 235).sum())


@pytest.mark.timeout(600)
def test_the_participant_view_shows_the_arm_and_the_blind_label(tmp_path: Path, record_property) -> None:
    for tool in ("Xvfb", "xwd"):
        if shutil.which(tool) is None:
            pytest.skip(f"{tool} is not installed (Debian: apt-get install xvfb x11-apps)")
    xvfb, display = _xvfb(tmp_path)
    try:
        plain, _ = _run_study(tmp_path, "no_view", display, view=False)
        shown, image = _run_study(tmp_path, "view", display, view=True)
    finally:
        _stop(xvfb, signal.SIGTERM)
    assert "Participant view open" not in plain
    assert "Participant view open" in shown, shown[-3000:]
    assert image is not None, "no screenshot was taken during the trial"
    from PIL import Image

    Image.fromarray(image).save(tmp_path / "view.png")
    if os.environ.get("STUDY_VIEW_PNG"):
        Image.fromarray(image).save(os.environ["STUDY_VIEW_PNG"])
    window = image[:VIEW_H, :VIEW_W]
    assert arm_blob(window) >= ARM_BLOB_PX, f"no arm in the view (see {tmp_path / 'view.png'})"
    assert table_pixels(window) > 2000, f"the table is not drawn (see {tmp_path / 'view.png'})"
    assert _bright_text(window[:60, :320]) > 80, "no label text at the top left"
    assert _time_left_drawn(window), "no time left at the top right"
    assert _bright_text(window[-70:, :560]) < 20, "a mode shown in a map's trial"  # (mode switching only)
    assert image[VIEW_H:, :].std() < 1 and image[:, VIEW_W:].std() < 1, "something drawn outside the window"

    log = (participant_dir(tmp_path / "view", 1).root / "view.log").read_text()
    assert "showing 'interface A'" in log, log
    for text in (log, shown):
        assert not re.search(rf"\b{MAP}\b", text, re.IGNORECASE), f"the map's name is shown:\n{text}"
    rates = [float(x) for x in re.findall(r"participant view: ([0-9.]+) frames/s", log)]
    record_property("view_fps", rates)
    record_property("screenshot", str(tmp_path / "view.png"))

    for name in ("no_view", "view"):
        cycles, late = _late_cycles(tmp_path / name)
        record_property(f"{name}_cycles", cycles)
        record_property(f"{name}_late_cycles", late)
        record_property(f"{name}_late_percent", round(100.0 * late / max(cycles, 1), 2))
        print(f"{name}: {late} of {cycles} cycles late ({100.0 * late / max(cycles, 1):.1f} %)")
        assert cycles > 0.1 * TRIAL_S * 100, f"{name}: the sim ran {cycles} cycles in a {TRIAL_S:g} s trial"
        line = next(x for x in (tmp_path / f"{name}.out").read_text().splitlines() if "control loop:" in x)
        if "over the 1 % budget" in line:  # the study names its own simulated participant as a cause
            assert "the simulated participant decides in the control loop's process" in line, line
    print("view frames/s:", rates, "screenshot:", tmp_path / "view.png")


def test_view_without_a_display_is_refused_in_one_line(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    env["PYTHONPATH"] = str(REPO)
    done = subprocess.run([sys.executable, "-c", STUDY, "--participant", "1", "--study-dir", str(tmp_path),
                           "--joy", "sim_user", "--view"], env=env, cwd=REPO, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 1, done.stdout + done.stderr
    assert "--view needs a display" in done.stderr and "Traceback" not in done.stderr, done.stderr
    assert not (tmp_path / "participant_01").exists()
