"""The greedy simulated user's cost per decision: why `study --joy sim_user` makes the sim late.

    .venv/bin/python bench/bench_sim_user.py [--map models/ae.pt] [--calls 200]

Prints the CPU first (bench/cpu_info.py), then median and p99 (ms) of one decision,
`GreedyMapPolicy.choose` on the Panda from home towards a target 13 cm away, and of its parts:
one `velocity` call (a map batch over the candidates), `ActionMap.batch` at several row
counts (it grows with the rows: compute, not call overhead) and the forward kinematics of the
candidates. The user decides about 25 times a second in the trial graph's single-threaded
executor, beside the sim's 100 Hz tick (a cycle is late after a 15 ms gap). One process, one
torch thread, as the mapper runs.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch
from cpu_info import print_header

from actionmap_teleop.maps.model_file import load_map
from actionmap_teleop.robot.profile import default_profile
from actionmap_teleop.sim_user.plan import Target
from actionmap_teleop.sim_user.policies import GreedyMapPolicy


def timed(fn, calls: int) -> str:
    times = []
    for _ in range(calls):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    ms = np.array(times) * 1e3
    return f"median {np.median(ms):.3f} ms, p99 {np.percentile(ms, 99):.3f} ms"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--map", default="models/ae.pt")
    parser.add_argument("--calls", type=int, default=200)
    args = parser.parse_args()
    torch.set_num_threads(1)
    print_header()
    profile = default_profile()
    action_map = load_map(args.map, robot=profile)
    policy = GreedyMapPolicy(action_map, profile=profile)
    q = np.asarray(profile.home, dtype=float)
    position, rotation = policy.kin.forward(q)
    target = Target("bench", position + np.array([0.1, 0.05, -0.05]), rotation, 0.01, 0.1, 10.0)
    rng = np.random.default_rng(0)
    actions = policy.candidates(rng)
    states = np.repeat(q[None], len(actions), axis=0)
    print(f"{args.map}: {len(actions)} candidates, {policy.config.steps} look-ahead steps, 1 torch thread")
    print(f"  choose (one decision)       : {timed(lambda: policy.choose(q, target, rng), args.calls)}")
    print(f"  velocity (one map batch)    : {timed(lambda: policy.velocity(states, actions), args.calls)}")
    for rows in (2, 25, 50, 100, 200):
        qs, acts = np.repeat(q[None], rows, axis=0), np.repeat(actions[:1], rows, axis=0)
        figure = timed(lambda qs=qs, acts=acts: action_map.batch(qs, acts), args.calls)
        print(f"  ActionMap.batch, {rows:3d} rows : {figure}")
    print(f"  forward kinematics x{len(states)}   : "
          f"{timed(lambda: [policy.kin.forward(x) for x in states], args.calls)}")


if __name__ == "__main__":
    main()
