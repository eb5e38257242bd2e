#!/usr/bin/env python3
"""Record the simulated user doing the cup task as the bundled joystick recording, bags/demo_joy.

    python scripts/record_demo_joy_bag.py [--seeds 1,2,0,3] [--out bags/demo_joy] [--force]
                                        [--replays 2] [--domain-id D]

The recording is a run of the simulated user doing the whole cup task (pick, pour, drop the
cup in the bin) with the bundled SCN map through the real live graph: one study_sim trial
(actionmap_teleop.study.simulated.run_trial: sim_user -> /joy -> joy_input -> mapper ->
sim_robot, gripper_button, task_monitor; the greedy user, `greedy_map`, seed SEED, the
sim_user's default settings of config/sim_user.yaml). Its /joy is what the user published:
the Logitech layout's 6 axes and 12 buttons, the stick on axes 0/1 and the gripper button
(button 0: the grasp, then the release) pressed inside it, at the user's 50 Hz.

Each message is stamped in the sim's time, not the wall clock's: the sim integrates a
fixed 1/rate_hz per control tick, and on a loaded machine ticks come late and are lost
(the greedy user drove a sim ticking at 50-60 Hz of its nominal 100 here), so a recording
in wall time replayed open loop would move the arm further or less far than it moved
while recording. A /joy message received between the sim's joint states k and k+1 (the
sim publishes one per tick) gets the time (k + fraction) * dt. `teleop` replays it with
joy_player paced by /joint_states (one dt per tick), the same input at the same sim time.

Checks, and exit status 1 if one fails: the trial is a full success with no joint-limit
status (mapper or sim, from /diagnostics) and no refused collision; then `--replays`
replays of the new bag through `teleop`'s graph (open loop) each end in a full success
without either. The trial runs in real time, so a re-run with the same seed gives a similar
but not the same recording (the machine's timing enters the closed loop).

Status (issue 17 item 4, not done): on the loaded 2-core machine no recording made so far
replays to a full success. Replays diverge from the recording, and from each other, within
about a second (0.1-0.3 rad in joint space after 100 ticks), even paced by the sim's ticks:
the executor's order of sim tick vs joy -> joy_input -> mapper -> command is not fixed under
load, and the greedy user changes its action every few ticks. The script therefore exits 1
and leaves bags/demo_joy (the 26 s scripted session of scripts/make_demo_joy_bag.py) as it
is. Closed-loop trials of the same seed also differ from run to run (full successes in
18-22 s at load ~4, partial ones in 60 s at load ~8).
"""

from __future__ import annotations

import argparse
import bisect
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from actionmap_teleop.joy.bag import iter_messages, read_joy_bag, write_joy_bag  # noqa: E402

SEEDS = (1, 2, 0, 3)  # tried in this order; the first that passes every check is written
INTERFACE = "scn"
TIME_LIMIT_S = 60.0  # of user time: a trial that needs longer is not a demo
START_NS = 1_767_225_600 * 1_000_000_000  # 2026-01-01T00:00:00Z: the bag's time origin
SAFETY = ("JOINT_LIMIT", "COLLISION_REFUSED")
# The recorded user holds each decision longer and without stick noise: an open-loop replay
# whose input changes are 1 tick early or late here and there (the executor's order under
# load) then drifts far less than one of a user changing the stick at every message.
USER = {"decision_hz": 5.0, "stick_noise": 0.0}


def sim_time_joy(trial_bag: Path, dt: float) -> list[tuple[int, list[float], list[int]]]:
    """The trial's /joy as (t_ns, axes, buttons), t the sim's time (ticks x dt) from START_NS."""
    ticks: list[int] = []
    joys = []
    for m in iter_messages(trial_bag, ["/joint_states", "/joy"]):
        if m.topic == "/joint_states":
            ticks.append(m.t_ns)
        else:
            joys.append((m.t_ns, [float(a) for a in m.msg.axes], [int(b) for b in m.msg.buttons]))
    if len(ticks) < 2 or not joys:
        raise RuntimeError(f"{trial_bag} has no joint states or no /joy")
    out = []
    for t, axes, buttons in joys:
        k = min(max(bisect.bisect_right(ticks, t) - 1, 0), len(ticks) - 2)
        frac = min(max((t - ticks[k]) / max(ticks[k + 1] - ticks[k], 1), 0.0), 1.0)
        out.append((k + frac, axes, buttons))
    k0 = out[0][0]
    samples = [(START_NS + int(round((k - k0) * dt * 1e9)), axes, buttons) for k, axes, buttons in out]
    for i in range(1, len(samples)):  # strictly increasing (two messages inside one tick stay ordered)
        if samples[i][0] <= samples[i - 1][0]:
            samples[i] = (samples[i - 1][0] + 1000, *samples[i][1:])
    return samples


def problems(outcome: dict | None, safety: dict[str, tuple[float, int]]) -> list[str]:
    found = []
    if outcome is None or outcome.get("outcome") != "full":
        found.append(f"not a full success: {outcome and outcome.get('outcome')} "
                     f"(missing {outcome and outcome.get('missing')})")
    found += [f"{code}: {s:.2f} s ({n}x)" for code, (s, n) in safety.items() if n]
    return found


def _safety_of(status: dict) -> dict[str, tuple[float, int]]:
    return {code: (sum(c.get(code, {}).get("s", 0.0) for c in status.values()),
                   sum(c.get(code, {}).get("n", 0) for c in status.values())) for code in SAFETY}


def _describe(outcome: dict | None) -> str:
    if outcome is None:
        return "no outcome"
    times = ", ".join(f"{k} {v:.1f} s" for k, v in outcome["times"].items() if v is not None)
    return f"{outcome['outcome']} ({times})"


def attempt(seed: int, out: Path, replays: int, domain_id: int | None, dt: float) -> bool:
    """One trial with this seed, its recording written to `out` and replayed: True if all passed."""
    from actionmap_teleop.cli import teleop
    from actionmap_teleop.study.simulated import TrialSpec, run_trial

    with tempfile.TemporaryDirectory() as tmp:
        spec = TrialSpec(INTERFACE, seed, time_limit=TIME_LIMIT_S, user_overrides=dict(USER),
                         domain_id=domain_id)
        record = run_trial(spec, Path(tmp) / "trial")
        found = problems(record.outcome, _safety_of(record.status))
        print(f"trial: {INTERFACE}, seed {seed}: {_describe(record.outcome)}, {record.elapsed_s:.1f} s "
              f"of wall time, ended by {record.ended_by}; status {record.status}", flush=True)
        if found:
            print("  no demo: " + "; ".join(found), flush=True)
            return False
        samples = sim_time_joy(Path(record.bag), dt)
    count = write_joy_bag(out, samples, "/joy", overwrite=True)
    back = read_joy_bag(out)
    assert len(back) == count
    axes = np.array([s.axes for s in back])
    buttons = np.array([s.buttons for s in back])
    presses = np.sum(np.diff(buttons, axis=0) > 0, axis=0)
    print(f"wrote {out}: {count} Joy messages on /joy, {(back[-1].t_ns - back[0].t_ns) * 1e-9:.2f} s of "
          f"sim time, {axes.shape[1]} axes in [{axes.min():.2f}, {axes.max():.2f}], button presses "
          f"{ {b: int(n) for b, n in enumerate(presses) if n} }", flush=True)
    ok = True
    for i in range(replays):
        replay = teleop.parse_args(["--map", INTERFACE, "--bag", str(out), "--duration", "90"])
        summary = teleop.run(replay)
        found = problems(summary["outcome"], summary["safety"])
        print(f"replay {i + 1}: {_describe(summary['outcome'])}, {summary['wall_s']:.1f} s of wall time"
              + (": " + "; ".join(found) if found else ""), flush=True)
        ok = ok and not found
    return ok


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", default=",".join(map(str, SEEDS)),
                        help=f"the simulated user's seeds to try in order ({','.join(map(str, SEEDS))})")
    parser.add_argument("--out", type=Path, default=ROOT / "bags" / "demo_joy")
    parser.add_argument("--force", action="store_true", help="replace an existing bag")
    parser.add_argument("--replays", type=int, default=2, help="replays through teleop that must succeed (2)")
    parser.add_argument("--domain-id", type=int, help="ROS domain id of the graphs")
    args = parser.parse_args(argv)
    if args.out.exists() and not args.force:
        parser.error(f"{args.out} exists (--force replaces it)")

    from actionmap_teleop.resources import config_file
    from actionmap_teleop.ros.params import load_yaml_parameters

    dt = 1.0 / float(load_yaml_parameters(config_file("sim_robot.yaml"), "sim_robot")["rate_hz"])
    with tempfile.TemporaryDirectory() as tmp:
        candidate = Path(tmp) / "demo_joy"
        for seed in (int(s) for s in args.seeds.split(",")):
            if attempt(seed, candidate, args.replays, args.domain_id, dt):
                if args.out.exists():
                    shutil.rmtree(args.out)
                shutil.copytree(candidate, args.out)
                print(f"record_demo_joy_bag: {args.out} is seed {seed}'s run")
                return 0
    print("record_demo_joy_bag: no seed gave a demo; try other --seeds", file=sys.stderr)
    return 1


if __name__ == "__main__":
    raise SystemExit(main())
