"""Auto-segmentation sample by sample, on a clock the test sets (data.demo_recorder, no ROS):
a rest shorter than idle_timeout inside a demo is kept whole once motion resumes, the rest
that ends it is dropped, and the demo opens with the pose before the motion. After a stop
mid-motion, motion starts the next demo only once the arm has been at rest. The node tests
(test_record_demo_auto_segment.py) see this through DDS timing; here every sample is counted."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from actionmap_teleop.data.demo_recorder import SPEED_WINDOW, DemoRecorder, RecorderSettings
from actionmap_teleop.data.joint_bags import read_joint_state_bag
from actionmap_teleop.robot.panda import ARM_JOINTS
from actionmap_teleop.ros.bag import make_stamp, typestore

PERIOD_NS = 10_000_000  # 100 Hz
IDLE = 0.5  # s


class Lines:
    def __init__(self) -> None:
        self.lines: list[str] = []

    def info(self, message: str) -> None:
        self.lines.append(message)

    warn = error = info


class Arm:
    """Joint states at 100 Hz into a recorder whose clock is the sample time."""

    def __init__(self, out: Path) -> None:
        self.t_ns = 0
        self.log = Lines()
        self.rec = DemoRecorder(RecorderSettings(out, "/joint_states", "/joint_states", tuple(ARM_JOINTS),
                                                 auto=True, start_speed=0.05, idle_timeout=IDLE),
                                self.log, lambda: self.t_ns)
        self.q0 = 0.0
        store = typestore()
        self._js, self._header = store.types["sensor_msgs/msg/JointState"], store.types["std_msgs/msg/Header"]

    def run(self, samples: int, speed: float) -> None:
        """`samples` periods with joint 1 at `speed` rad/s; the recorder ticks every 50 ms."""
        for _ in range(samples):
            self.t_ns += PERIOD_NS
            self.q0 += speed * PERIOD_NS * 1e-9
            q = np.zeros(7)
            q[0] = self.q0
            header = self._header(stamp=make_stamp(self.t_ns), frame_id="")
            msg = self._js(header=header, name=list(ARM_JOINTS), position=q, velocity=np.zeros(0),
                           effort=np.zeros(0))
            assert self.rec.take_sample(list(ARM_JOINTS), list(q), self.t_ns, msg) is None
            if self.t_ns % (5 * PERIOD_NS) == 0:
                assert self.rec.tick(self.t_ns) is None


def test_a_short_rest_is_kept_and_the_final_rest_dropped(tmp_path) -> None:
    arm = Arm(tmp_path)
    arm.run(50, 0.0)
    arm.run(50, 1.0)  # moving: the demo starts
    arm.run(30, 0.0)  # 0.3 s at rest, < idle_timeout
    arm.run(50, 1.0)
    moved_until = arm.q0
    arm.run(100, 0.0)  # 1 s at rest: the demo ends after 0.5 s of it
    arm.rec.close()
    assert [d.name for d in arm.rec.saved] == ["demo_000"], arm.log.lines
    track = read_joint_state_bag(arm.rec.saved[0].path)
    steps = np.diff(np.round(track.times / (PERIOD_NS * 1e-9)))
    assert np.all(steps == 1), steps  # every sample from the first to the last: the short rest whole
    q = track.positions[:, 0]
    assert q[0] == 0.0 and q[-1] == moved_until  # opens at rest before the motion, ends where it stopped
    window = SPEED_WINDOW / (PERIOD_NS * 1e-9)  # samples
    assert 1 <= np.count_nonzero(q == 0.0) <= 2 * window + 1  # the pre-roll
    # The final rest is dropped but for the samples it takes to see it (of its 50 before the stop).
    assert np.count_nonzero(q == moved_until) <= 2 * window + 1
    assert any("stopped demo_000 (0.5 s at rest)" in line for line in arm.log.lines), arm.log.lines


def test_after_a_stop_mid_motion_the_next_demo_waits_for_a_rest(tmp_path) -> None:
    arm = Arm(tmp_path)
    arm.run(20, 0.0)
    arm.run(20, 1.0)
    assert arm.rec.recording == "demo_000"
    ok, text = arm.rec.stop("stop service")
    assert ok and "saved demo_000" in text, text
    arm.run(50, 1.0)  # still moving: no new demo
    assert arm.rec.recording is None
    arm.run(10, 0.0)  # at rest for a window: armed again
    assert arm.rec.recording is None
    arm.run(10, 1.0)
    assert arm.rec.recording == "demo_001"
    arm.rec.close()
    assert [d.name for d in arm.rec.saved] == ["demo_000", "demo_001"]
