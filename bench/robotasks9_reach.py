"""How many of RoboTasks9's nine demos of each task every arm reaches, retargeted by IK.

    .venv/bin/python bench/robotasks9_reach.py [--robots ur5,ur10,xarm7,so101,panda]
        [--tasks ...] [--data DIR] [--processes 2] [--out docs/results/robotasks9_reach.md]

Placement and criterion: data/robotasks9_retarget.py (the Panda's base frame is the arm's,
x, y scaled by the profile's scene scale; grasp point to grasp point; IK residual <= 0.1 mm
and 1 mrad, joint limits, no joint faster than its URDF limit between samples). The Panda
row retargets the data onto the arm it was recorded on: the criterion's sanity check.
Prints the CPU first (bench/cpu_info.py) and writes the table as Markdown to --out.
"""

from __future__ import annotations

import argparse
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from cpu_info import header

from actionmap_teleop.data.robotasks9 import ALL_TASKS, RECORDED_ON, load_joints
from actionmap_teleop.data.robotasks9_retarget import max_joint_step, retarget_task
from actionmap_teleop.robot.profile import bundled_profile

REPO = Path(__file__).resolve().parents[1]
DEFAULT_DATA = REPO.parent / "shared" / "datasets" / "robotasks9"


def one(job: tuple[str, str, str, bool]) -> tuple[str, str, int, int, str, float]:
    """(robot, task) -> reachable, demos, why the others are not, seconds."""
    robot, task, data, use_cache = job
    profile = bundled_profile(robot)
    r = retarget_task(data, task, profile, use_cache=use_cache)
    why = ", ".join(f"{x.demo}: {x.reason} @{x.failed_sample}" for x in r.reach if not x.reachable)
    jumps = [x.demo for x in r.reach if x.reason == "jump"]
    if robot == RECORDED_ON and jumps:  # do the Panda's own joint-space demos jump there too?
        why += "; " + panda_conversion_speeds(data, task, profile, jumps)
    return robot, task, r.n_reachable, len(r.reach), why, r.seconds


def panda_conversion_speeds(data: str, task: str, profile, demos: list[int]) -> str:
    """The fastest joint step of the Panda conversion's (load_joints) demos, over the velocity limit."""
    step = max_joint_step(profile)
    trajectories = load_joints(data, task).demonstrations.trajectories
    parts = []
    for d in demos:
        ratio = np.abs(np.diff(trajectories[d], axis=0)) / step
        t = int(np.argmax(ratio.max(axis=1)))
        parts.append(f"demo {d} {ratio.max():.2f}x at sample {t + 1}")
    lead = "the Panda conversion (load_joints) moves a joint faster than its velocity limit: "
    return lead + ", ".join(parts)


def table(results: dict, robots: list[str], tasks: list[str]) -> list[str]:
    lines = ["| robot | " + " | ".join(tasks) + " | all |", "|---" * (len(tasks) + 2) + "|"]
    for robot in robots:
        cells = [f"{results[robot, t][0]}/{results[robot, t][1]}" for t in tasks]
        total = sum(results[robot, t][0] for t in tasks)
        lines.append(f"| {robot} | " + " | ".join(cells) + f" | {total}/{9 * len(tasks)} |")
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", default="ur5,ur10,xarm7,so101,panda")
    ap.add_argument("--tasks", default=",".join(ALL_TASKS))
    ap.add_argument("--data", default=str(DEFAULT_DATA), help="RoboTasks9 folder")
    ap.add_argument("--processes", type=int, default=2, help="worker processes (2: the machine's share)")
    ap.add_argument("--no-cache", action="store_true", help="recompute instead of reading cached results")
    ap.add_argument("--out", default=None, help="write the Markdown report here")
    args = ap.parse_args(argv)
    robots, tasks = args.robots.split(","), args.tasks.split(",")
    cpu = header(matmul=False)
    print(cpu, flush=True)
    jobs = [(r, t, args.data, not args.no_cache) for r in robots for t in tasks]
    start = time.perf_counter()
    results, notes = {}, []
    with ProcessPoolExecutor(max_workers=max(1, args.processes)) as pool:
        for robot, task, n, total, why, secs in pool.map(one, jobs):
            results[robot, task] = (n, total)
            extra = f"  unreachable {why}" if why else ""
            print(f"{robot:6s} {task:22s} {n}/{total} reachable ({secs:.1f} s){extra}", flush=True)
            if why:
                notes.append(f"- {robot} {task}: demo {why}")
    wall = time.perf_counter() - start
    lines = table(results, robots, tasks)
    print("\n".join(lines))
    print(f"wall time {wall:.0f} s on {args.processes} processes")
    if args.out:
        write_report(Path(args.out), cpu, lines, notes, wall, args.processes)
    return 0


def write_report(out: Path, cpu: str, lines: list[str], notes: list[str], wall: float,
                 processes: int) -> None:
    cmd = "`.venv/bin/python bench/robotasks9_reach.py --out docs/results/robotasks9_reach.md`"
    text = [
        "# RoboTasks9 retargeted by IK: reachable demos of 9, per arm and task", "",
        f"Made by {cmd} ({wall:.0f} s on {processes} processes, results cached per arm and task).",
        "", "```", cpu, "```", "",
        "Placement: the Panda's base frame is the arm's base frame, x, y scaled about the base by the "
        "profile's `scene: {scale}` (xarm7: 0.9, the others 1.0), z kept. The demo's Panda grasp point "
        "(`panda_hand_tcp`) is the target of the arm's grasp point, its orientation turned about the "
        "tool's z axis by the yaw between the two arms' grasp frames at home. A demo is reachable when "
        "IK (`ArmKinematics.ik`, the Panda conversion's settings, null space pulled to the arm's home) "
        "follows every sample within 0.1 mm and 1 mrad, inside the joint limits, with no joint moving "
        "faster between two samples than its URDF velocity limit (60 Hz), from the arm's home, the "
        "start of a demo already converted, or one of 16 random postures "
        "(`actionmap_teleop/data/robotasks9_retarget.py`).", "",
        *lines, "",
        "The Panda row retargets the data onto the arm they were recorded on (grasp point to grasp "
        "point, no scaling): a check of the criterion, continuity included, which the Panda's own "
        "joint-space conversion (`data/robotasks9.py`) does not apply. An arm of fewer than 6 joints "
        "(so101: 5) cannot hold a 6-D hand pose in general, so its demos fail from the first sample.", "",
        "Unreachable demos (`pose`: the IK residual exceeds the tolerance at that sample, out of the "
        "workspace or the joint limits; `jump`: the solution jumps, e.g. through a wrist singularity; "
        "the sample the best start reached):", "",
        *(notes or ["- none"]), "",
        "Training on an arm: `train --robot R --data robotasks9:DIR/TASK` uses the reachable demos and "
        "says how many; a task with none is refused.", "",
    ]
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(text))
    print(f"wrote {out}")


if __name__ == "__main__":
    sys.exit(main())
