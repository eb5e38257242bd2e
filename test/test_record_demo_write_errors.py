"""record_demo never loses a demo quietly. The real node process, driven over DDS, on a full
disk (a 1 MB tmpfs) and a read-only folder: a write error ends the demo with what was
committed (the bag loads), ~/status goes to ERROR with the reason, ~/stop replies
success: false with it, the next ~/start fails with the reason while the disk is still
full or read-only and works once it is not, and the writer thread lives on to save it.
It used to log one ERROR, lose its writer thread (AttributeError) and answer every later
~/start and ~/stop with success while writing nothing.

The tmpfs needs root (the suite runs as root here): skipped with the reason elsewhere; the
read-only folder is then a chmod 555 directory."""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from ros_graph import RosGraph
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from actionmap_teleop.data.joint_bags import read_joint_state_bag
from actionmap_teleop.robot.profile import load_profile
from actionmap_teleop.ros import topics

PERIOD = 0.005  # s: 200 Hz joint states
FREE = 96 * 1024  # bytes left on the full disk when the first demo starts


@contextlib.contextmanager
def tmpfs(path: Path, options: str) -> Iterator[Path]:
    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root")
    path.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)],
                             capture_output=True, text=True)
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {mounted.stderr.strip()}")
    try:
        yield path
    finally:
        subprocess.run(["umount", "-l", str(path)], capture_output=True)


def fill(path: Path, leave: int = 0) -> None:
    """Fill the disk holding `path` (a new file there), leaving about `leave` bytes."""
    with path.open("wb", buffering=0) as f, contextlib.suppress(OSError):
        while f.write(b"\0" * 4096):
            pass
    os.truncate(path, max(0, path.stat().st_size - leave))


class Recorder:
    """The record_demo executable in a graph of its own, joint states at 200 Hz, its services
    and its ~/status as the test's node sees them."""

    def __init__(self, g: RosGraph, output_dir: Path) -> None:
        self.g = g
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "actionmap_teleop.nodes.record_demo", "--ros-args",
             "-p", f"output_dir:={output_dir}"],
            env={**os.environ, "ROS_DOMAIN_ID": str(g.domain_id)}, stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT, text=True)
        node = g.node("driver")
        self.statuses: list[DiagnosticStatus] = []
        node.create_subscription(DiagnosticStatus, "/record_demo/status", self.statuses.append,
                                 topics.STATUS_QOS)
        self.start_client = node.create_client(Trigger, "/record_demo/start")
        self.stop_client = node.create_client(Trigger, "/record_demo/stop")
        pub = node.create_publisher(JointState, topics.JOINT_STATES, 100)
        joints, home = list(load_profile("panda").arm_joints), load_profile("panda").home_pose()
        self.sent = 0

        def publish() -> None:
            q = home.copy()
            q[0] += 1e-4 * self.sent
            pub.publish(JointState(name=joints, position=q.tolist()))
            self.sent += 1

        node.create_timer(PERIOD, publish)
        assert g.spin_until(lambda: self.start_client.service_is_ready() and pub.get_subscription_count() > 0
                            and bool(self.statuses), timeout=60.0), "record_demo did not come up"
        g.spin_for(1.0)  # another process's services: see RosGraph.call

    def call(self, client) -> Trigger.Response:
        return self.g.call(client, timeout=40.0)

    def start(self) -> Trigger.Response:
        return self.call(self.start_client)

    def stop(self) -> Trigger.Response:
        return self.call(self.stop_client)

    def status(self) -> str:
        return self.statuses[-1].message

    def wait_status(self, code: str, timeout: float) -> str:
        assert self.g.spin_until(lambda: self.status().startswith(code + ":"), timeout=timeout), self.status()
        assert self.statuses[-1].level == (DiagnosticStatus.ERROR if code == "ERROR" else DiagnosticStatus.OK)
        return self.status()

    def finish(self) -> str:
        self.proc.terminate()
        out = self.proc.communicate(timeout=30)[0]
        assert self.proc.returncode == 0, out
        assert "Traceback" not in out and "Exception in thread" not in out, out
        return out


def record_one(rec: Recorder, name: str) -> None:
    """A demo on a disk with room: it starts, records, stops and is saved."""
    started = rec.start()
    assert started.success and started.message.startswith(f"recording {name}"), started.message
    rec.wait_status("RECORDING", 10.0)
    rec.g.spin_for(1.0)
    stopped = rec.stop()
    assert stopped.success and f"saved {name}" in stopped.message, stopped.message
    rec.wait_status("IDLE", 10.0)


def test_a_full_disk_ends_the_demo_with_what_was_committed(tmp_path, record_property) -> None:
    with tmpfs(tmp_path / "disk", "size=1m") as disk, RosGraph() as g:
        fill(disk / "filler", leave=FREE)
        rec = Recorder(g, disk / "demos")
        try:
            started = rec.start()
            assert started.success, started.message
            t0 = time.monotonic()
            error = rec.wait_status("ERROR", 60.0)  # 96 KB of 200 Hz joint states: a few seconds
            full_after = time.monotonic() - t0
            assert "writing demo_000 failed" in error and "committed sample(s)" in error, error
            assert "full" in error or "No space" in error, error
            stopped = rec.stop()
            assert not stopped.success and "demo_000" in stopped.message and "committed" in stopped.message

            fill(disk / "filler2")  # whatever the failed transaction gave back
            refused = rec.start()
            assert not refused.success and "cannot record demo_001" in refused.message, refused.message
            assert "full" in refused.message or "No space" in refused.message, refused.message
            rec.wait_status("ERROR", 5.0)

            (disk / "filler").unlink()
            (disk / "filler2").unlink()
            record_one(rec, "demo_001")  # space is back: the writer thread is alive
        finally:
            out = rec.finish()
    assert "saved demo_001" in out, out
    assert out.count("writing demo_000 failed") == 1, out  # one ERROR line, not one per message
    record_property("observed", f"disk full {full_after:.1f} s into demo_000: status ERROR, ~/stop "
                                "success false with the reason, ~/start refused while full, works once "
                                "space is back (demo_001 saved)")


def test_the_failed_demo_keeps_its_committed_samples(tmp_path) -> None:
    with tmpfs(tmp_path / "disk", "size=1m") as disk, RosGraph() as g:
        fill(disk / "filler", leave=FREE)
        rec = Recorder(g, disk / "demos")
        try:
            assert rec.start().success
            error = rec.wait_status("ERROR", 60.0)
            committed = int(error.split("with its ")[1].split(" committed")[0])
        finally:
            rec.finish()
        track = read_joint_state_bag(disk / "demos" / "demo_000")  # an unfinished bag: no metadata.yaml
    assert committed > 10 and len(track.times) == committed, (committed, len(track.times))


@contextlib.contextmanager
def read_only_folder(tmp_path: Path) -> Iterator[tuple[Path, Callable[[], object]]]:
    """A folder that cannot be written, and a function that makes it writable again."""
    if os.geteuid() != 0:
        folder = tmp_path / "ro"
        folder.mkdir()
        folder.chmod(0o555)
        try:
            yield folder, lambda: folder.chmod(0o755)
        finally:
            folder.chmod(0o755)
        return
    with tmpfs(tmp_path / "ro", "ro,size=1m") as folder:
        yield folder, lambda: subprocess.run(["mount", "-o", "remount,rw", str(folder)], check=True)


def test_a_read_only_folder_refuses_the_start_with_the_reason(tmp_path, record_property) -> None:
    with read_only_folder(tmp_path) as (folder, make_writable), RosGraph() as g:
        rec = Recorder(g, folder)
        try:
            refused = rec.start()
            assert not refused.success and "cannot record demo_000" in refused.message, refused.message
            assert "Read-only file system" in refused.message or "Permission denied" in refused.message
            error = rec.wait_status("ERROR", 5.0)
            why = "Read-only file system" if "Read-only file system" in error else "Permission denied"
            again = rec.stop()
            assert not again.success and "not recording" in again.message and "demo_000" in again.message
            make_writable()
            record_one(rec, "demo_000")
        finally:
            out = rec.finish()
    assert "saved demo_000" in out, out
    record_property("observed", f"read-only folder: ~/start success false ('{why}'), status ERROR; "
                                "writable again: the next ~/start records and saves")
