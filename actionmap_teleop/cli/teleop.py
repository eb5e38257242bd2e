"""`teleop`: the whole live loop in one process (ROS 2 launch is not on PyPI).

    teleop [--map scn|scn_loss|scl|ae|ae_loss|mode_switching] [--model FILE] [--allow-list FILE]
           [--no-model-check] [--bag DIR] [--duration S] [--plot PNG] [--viewer]

Starts the sim robot, the chosen interface (joy_input + mapper for a learned map, or
mode_switch) and a Joy bag player on one executor. Headless, it runs until the bag
ends, then prints a summary (distance the hand travelled, modes used, final pose) and
writes a PNG of the hand path.

Safety defaults: DDS discovery stays on this machine (ROS_AUTOMATIC_DISCOVERY_RANGE=
LOCALHOST unless the user set it), and a map file is loaded only if its SHA-256 is in the
bundled models/MANIFEST.json or in `--allow-list` (`--no-model-check`: development only).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

LEARNED_MAPS = ("scn", "scn_loss", "scl", "ae", "ae_loss")
INTERFACES = (*LEARNED_MAPS, "mode_switching")


def parse_args(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="teleop", description=__doc__.split("\n\n")[0])
    parser.add_argument("--map", choices=INTERFACES, default="scn", help="interface (default: scn)")
    parser.add_argument("--model", help="a TorchScript map file instead of the bundled one")
    parser.add_argument("--allow-list", help="trusted model digests (manifest JSON or sha256sum lines)")
    parser.add_argument("--no-model-check", action="store_true",
                        help="load the model without checking its SHA-256 (development only)")
    parser.add_argument("--bag", help="Joy bag to play (default: the bundled recording)")
    parser.add_argument("--duration", type=float, default=120.0, help="stop after this many seconds")
    parser.add_argument("--plot", type=Path, help="write the hand path to this PNG")
    parser.add_argument("--viewer", action="store_true", help="open MuJoCo's passive viewer")
    return parser.parse_args(argv)


def _interface_nodes(args: argparse.Namespace, context) -> list:
    if args.map == "mode_switching":
        from actionmap_teleop.nodes.mode_switch import ModeSwitchNode

        return [ModeSwitchNode(context=context)]
    from actionmap_teleop.nodes.joy_input import JoyInputNode
    from actionmap_teleop.nodes.mapper import MapperNode

    model = args.model or ""
    overrides = {"model": model} if model else {"default_model": f"{args.map}.pt"}
    if getattr(args, "allow_list", None):
        overrides["model_allow_list"] = args.allow_list
    if getattr(args, "no_model_check", False):
        overrides["verify_model"] = False
    return [JoyInputNode(context=context), MapperNode(context=context, overrides=overrides)]


def run(args: argparse.Namespace) -> dict:
    """Run the graph until the bag ends (or the duration passes); return the summary."""
    # Teleop traffic stays on this machine unless the user chose otherwise.
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from actionmap_teleop.eval.hand_path import HandPathRecorder
    from actionmap_teleop.nodes.joy_player import JoyPlayerNode
    from actionmap_teleop.nodes.sim_robot import SimRobotNode
    from actionmap_teleop.ros.runner import freeze_startup_objects

    context = rclpy.Context()
    rclpy.init(args=[], context=context)
    nodes = []
    try:
        nodes.append(SimRobotNode(context=context, overrides={"viewer": args.viewer}))
        nodes += _interface_nodes(args, context)
        recorder = HandPathRecorder(context=context)
        player = JoyPlayerNode(context=context, overrides={"bag_path": args.bag} if args.bag else None)
        nodes += [recorder, player]
        executor = SingleThreadedExecutor(context=context)
        for node in nodes:
            executor.add_node(node)
        freeze_startup_objects()
        end = time.monotonic() + args.duration
        while time.monotonic() < end and not player.finished:
            executor.spin_once(timeout_sec=0.05)
        settle = time.monotonic() + 0.5  # let the zero command and last states through
        while time.monotonic() < settle:
            executor.spin_once(timeout_sec=0.05)
        summary = recorder.summary(interface=args.map)
        if args.plot:
            recorder.plot(args.plot, title=f"hand path, {args.map}")
            summary["plot"] = str(args.plot)
        return summary
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.shutdown(context=context)


def format_summary(s: dict) -> str:
    p, rpy = np.asarray(s["final_position"]), np.degrees(s["final_rpy"])
    lines = [
        f"interface: {s['interface']}",
        f"duration: {s['duration_s']:.1f} s, {s['samples']} hand poses",
        f"hand travelled: {s['distance_m']:.3f} m",
        f"modes used: {', '.join(s['modes']) if s['modes'] else '-'}",
        f"final hand position: x={p[0]:.3f} y={p[1]:.3f} z={p[2]:.3f} m",
        f"final hand rpy: {rpy[0]:.1f} {rpy[1]:.1f} {rpy[2]:.1f} deg",
    ]
    if "plot" in s:
        lines.append(f"plot: {s['plot']}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        summary = run(args)
    except KeyboardInterrupt:
        return 0
    except (ValueError, FileNotFoundError, KeyError) as err:
        print(f"teleop: cannot start: {err}", file=sys.stderr)
        return 1
    print(format_summary(summary))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
