#!/usr/bin/env python3
"""Record the simulated user doing the cup task as the bundled joystick recording, bags/demo_joy.

    python scripts/record_demo_joy_bag.py [--seeds 1,2,0,3] [--out bags/demo_joy] [--force]
                                        [--replays 2] [--domain-id D] [--robot R]

`--robot R` (a bundled profile other than the Panda) records that arm's demo with its bundled
SCN map (models/R/scn.pt) into bags/demo_joy_R, which `teleop --robot R` replays by default.

The recording is a run of the simulated user doing the whole cup task (pick, pour, drop the
cup in the bin) with the bundled SCN map through the real live graph: one study_sim trial
(actionmap_teleop.study.simulated.run_trial: sim_user -> /joy -> joy_input -> mapper ->
sim_robot, gripper_button, task_monitor; the greedy user, `greedy_map`, seed SEED, the
sim_user's default settings of config/sim_user.yaml). Its /joy is what the user published:
the Logitech layout's 6 axes and 12 buttons, the stick on axes 0/1 and the gripper button
(button 0: the grasp, then the release) pressed inside it, one message per sim tick.

The trial runs in lockstep (actionmap_teleop.graph.live_loop): the sim steps once per
command, the mapper commands once per action and the user publishes one Joy per joint state,
its clock the sim's ticks. So the k-th /joy of the trial is the input of tick k whatever the
machine's speed, and the bag stores it at k * dt. `teleop` replays it in lockstep too (joy_player
`lockstep`: message k answers the k-th joint state), the same chain: the replay is the run.

Checks, and exit status 1 if one fails: the trial is a full success with no joint-limit
status (mapper or sim, from /diagnostics) and no refused collision; then `--replays`
replays of the new bag through `teleop` (the command `make demo` runs) each end in a full
success without either.

Measured on a 2-core AMD EPYC (AVX2): seed 1 is a full success (picked 8.2 s, poured 13.1 s, in
the bin 18.9 s), 1831 Joy messages = 18.3 s of sim time, only OK statuses; recording it again
gave the same 1831 messages, every one equal; a replay took 10.3 s of wall time.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from actionmap_teleop.ros.bag import iter_messages, read_joy_bag, write_joy_bag  # noqa: E402

SEEDS = (1, 2, 0, 3)  # tried in this order; the first that passes every check is written
INTERFACE = "scn"
TIME_LIMIT_S = 60.0  # of user time: a trial that needs longer is not a demo
START_NS = 1_767_225_600 * 1_000_000_000  # 2026-01-01T00:00:00Z: the bag's time origin
SAFETY = ("JOINT_LIMIT", "COLLISION_REFUSED")
USER: dict = {}  # the sim_user's settings of config/sim_user.yaml


def lockstep_joy(trial_bag: Path, dt: float) -> list[tuple[int, list[float], list[int]]]:
    """The trial's /joy as (t_ns, axes, buttons): message k (tick k of the lockstep run) at k * dt."""
    joys = [m.msg for m in iter_messages(trial_bag, ["/joy"])]
    if not joys:
        raise RuntimeError(f"{trial_bag} has no /joy")
    return [(START_NS + int(round(k * dt * 1e9)), [float(a) for a in j.axes], [int(b) for b in j.buttons])
            for k, j in enumerate(joys)]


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


def attempt(seed: int, out: Path, replays: int, domain_id: int | None, dt: float, robot: str) -> bool:
    """One trial with this seed, its recording written to `out` and replayed: True if all passed."""
    from actionmap_teleop.cli import teleop
    from actionmap_teleop.study.simulated import TrialSpec, run_trial

    with tempfile.TemporaryDirectory() as tmp:
        spec = TrialSpec(INTERFACE, seed, time_limit=TIME_LIMIT_S, user_overrides=dict(USER),
                         domain_id=domain_id, lockstep=True, robot=robot)
        record = run_trial(spec, Path(tmp) / "trial")
        found = problems(record.outcome, _safety_of(record.status))
        print(f"trial: {INTERFACE}, seed {seed}: {_describe(record.outcome)}, {record.elapsed_s:.1f} s "
              f"of wall time, ended by {record.ended_by}; status {record.status}", flush=True)
        if found:
            print("  no demo: " + "; ".join(found), flush=True)
            return False
        samples = lockstep_joy(Path(record.bag), dt)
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
        replay = teleop.parse_args(["--map", INTERFACE, "--bag", str(out), "--duration", "300",
                                    "--robot", robot])
        summary = teleop.run(replay)
        found = problems(summary["outcome"], summary["safety"])
        sim = "; sim time " + ", ".join(f"{k} {v:.1f} s" for k, v in summary.get("sim_times", {}).items()
                                        if v is not None)
        print(f"replay {i + 1}: {_describe(summary['outcome'])}{sim}, {summary['wall_s']:.1f} s of wall time"
              + (": " + "; ".join(found) if found else ""), flush=True)
        ok = ok and not found
    return ok


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", default=",".join(map(str, SEEDS)),
                        help=f"the simulated user's seeds to try in order ({','.join(map(str, SEEDS))})")
    parser.add_argument("--robot", default="panda", help="a bundled profile (default panda)")
    parser.add_argument("--out", type=Path, help="default bags/demo_joy (the Panda), bags/demo_joy_R")
    parser.add_argument("--force", action="store_true", help="replace an existing bag")
    parser.add_argument("--replays", type=int, default=2, help="replays through teleop that must succeed (2)")
    parser.add_argument("--domain-id", type=int, help="ROS domain id of the graphs")
    args = parser.parse_args(argv)
    from actionmap_teleop.graph import sim_tick_s
    from actionmap_teleop.resources import bundled_demo_bag_name

    args.out = args.out or ROOT / "bags" / bundled_demo_bag_name(args.robot)
    if args.out.exists() and not args.force:
        parser.error(f"{args.out} exists (--force replaces it)")

    dt = sim_tick_s()
    with tempfile.TemporaryDirectory() as tmp:
        candidate = Path(tmp) / "demo_joy"
        for seed in (int(s) for s in args.seeds.split(",")):
            if attempt(seed, candidate, args.replays, args.domain_id, dt, args.robot):
                if args.out.exists():
                    shutil.rmtree(args.out)
                shutil.copytree(candidate, args.out)
                print(f"record_demo_joy_bag: {args.out} is seed {seed}'s run")
                return 0
    print("record_demo_joy_bag: no seed gave a demo; try other --seeds", file=sys.stderr)
    return 1


if __name__ == "__main__":
    raise SystemExit(main())
