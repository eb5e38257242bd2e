"""A flood of Joy (10 000 messages/s): memory stays bounded (RSS), the latest input wins,
the control rate holds. The test floods for FLOOD_S = 3 s to keep the suite short; the
full 10 s runs with `python test/test_fault_flood.py` (prints the same measurements)."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from fault_support import CommandLog, StatusLog, rss_bytes, scn_loop, spawn
from ros_graph import RosGraph, next_domain_id, stop_process

from actionmap_teleop.ros.status import HALTING

FLOOD_S, RATE = 3.0, 10_000.0
INPUT_TIMEOUT, CONTROL_HZ = 0.2, 100.0


def run_flood(folder: Path, seconds: float) -> dict:
    domain = next_domain_id()
    with RosGraph(scn_loop(folder), domain_id=domain) as g:
        mapper = g["mapper"]
        node = g.node("flood_test")
        cmds, status = CommandLog(node), StatusLog(node, "/mapper/status")
        samples: list[tuple[float, str, float, int]] = []  # (t, frame_id, action age s, rss)

        def sample() -> None:
            a = mapper.action
            if a is not None:
                stamp_ns = a.header.stamp.sec * 10**9 + a.header.stamp.nanosec
                age = (node.get_clock().now().nanoseconds - stamp_ns) * 1e-9
                samples.append((time.monotonic(), a.header.frame_id, age, rss_bytes()))

        node.create_timer(0.05, sample)
        g.spin_for(1.0)
        rss_before = rss_bytes()
        flood = spawn(["flood", "--rate", str(RATE), "--seconds", str(seconds)], domain, folder / "flood.log")
        try:
            started = g.spin_until(lambda: any(s[1].isdigit() for s in samples), 60.0)
            assert started, (folder / "flood.log").read_text()
            t_start = next(s[0] for s in samples if s[1].isdigit())
            done = g.spin_until(lambda: any(s[1] == "final" for s in samples), seconds + 30.0)
            assert done, "the final message never won over the flood\n" + (folder / "flood.log").read_text()
            t_end = next(s[0] for s in samples if s[1] == "final")
            g.spin_for(0.3)
            flood.wait(timeout=30.0)
        finally:
            stop_process(flood)
        rss_after = rss_bytes()
        window = [s for s in samples if t_start + 0.5 <= s[0] <= t_end - 0.1]
        rss_early = next(s[3] for s in samples if s[0] >= t_start + 1.0)
        in_flood = [t for t, _ in cmds.commands if t_start + 0.5 <= t <= t_end - 0.1]
        span = (t_end - 0.1) - (t_start + 0.5)
        # Over a long flood the arm may reach a limit (JOINT_LIMIT, COLLISION_REFUSED): fine; a halt is not.
        halts = [c for t, c, _ in status.entries if t_start + 0.5 <= t <= t_end - 0.1 and c in HALTING]
        codes = sorted({c.name for t, c, _ in status.entries if t_start + 0.5 <= t <= t_end - 0.1 and c})
        return {
            "sent": (folder / "flood.log").read_text().strip().splitlines()[-1],
            "flood_s": t_end - t_start,
            "rss_before_mb": rss_before / 2**20,
            "rss_1s_mb": rss_early / 2**20,
            "rss_end_mb": max(s[3] for s in window) / 2**20,
            "rss_after_mb": rss_after / 2**20,
            "max_action_age_s": max(s[2] for s in window),
            "control_hz": len(in_flood) / span,
            "halting_status": len(halts),
            "codes": codes,
            "final_wins": mapper.action.header.frame_id == "final",
        }


def check(r: dict) -> None:
    assert r["final_wins"]
    assert r["rss_end_mb"] - r["rss_1s_mb"] < 25.0, f"RSS grew during the flood: {r}"
    assert r["rss_after_mb"] - r["rss_before_mb"] < 80.0, f"RSS after the flood: {r}"
    assert r["max_action_age_s"] < INPUT_TIMEOUT, f"the mapper worked on old input during the flood: {r}"
    assert r["halting_status"] == 0, f"the mapper halted during the flood: {r}"
    # Counted where a subscriber hears it, on a 2-core machine shared with the flood: a loose floor.
    assert r["control_hz"] > 0.4 * CONTROL_HZ, f"control rate collapsed: {r}"


def report(r: dict) -> str:
    return (f"[flood] {r['sent']}; RSS {r['rss_before_mb']:.1f} MB before, {r['rss_1s_mb']:.1f} at 1 s, "
            f"max {r['rss_end_mb']:.1f} during, {r['rss_after_mb']:.1f} after; held action at most "
            f"{r['max_action_age_s'] * 1e3:.0f} ms old; control {r['control_hz']:.1f} Hz; "
            f"halting statuses {r['halting_status']} (codes seen {r['codes']}); "
            f"final message won: {r['final_wins']}")


def test_flood_is_bounded_and_the_latest_input_wins(tmp_path, capsys, record_property) -> None:
    result = run_flood(tmp_path, FLOOD_S)
    record_property("observed", report(result).removeprefix("[flood] "))
    with capsys.disabled():
        print("\n" + report(result))
    check(result)


if __name__ == "__main__":  # the full 10 s flood
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        r = run_flood(Path(d), float(sys.argv[1]) if len(sys.argv) > 1 else 10.0)
    print(report(r))
    check(r)
