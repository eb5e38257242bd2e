"""`teleop`: the whole live loop in one process (ROS 2 launch is not on PyPI).

    teleop [--map scn|scn_loss|scl|ae|ae_loss|mode_switching] [--model FILE] [--allow-list FILE]
           [--no-model-check] [--bag DIR] [--duration S] [--plot PNG] [--viewer]
           [--video MP4] [--video-fps FPS] [--video-size WxH] [--record DIR]

Starts the sim robot, the chosen interface (joy_input + mapper for a learned map, or
mode_switch) and a Joy bag player on one executor. Headless, it runs until the bag
ends, then prints a summary (distance the hand travelled, modes used, final pose) and
writes a PNG of the hand path. `--video` records the run (joint states, cup, /joy and
/action, mode, the sim's status) to a bag (`--record`, default next to the video:
`<video>_bag/`) and, once the loop has ended, renders it to the MP4 with the `render`
tool in its own process (actionmap_teleop.cli.render): never inside the control loop.

Safety defaults: DDS discovery stays on this machine (ROS_AUTOMATIC_DISCOVERY_RANGE=
LOCALHOST unless the user set it), and a map file is loaded only if its SHA-256 is in the
bundled models/MANIFEST.json or in `--allow-list` (`--no-model-check`: development only).
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
from pathlib import Path

import numpy as np

from actionmap_teleop.graph import INTERFACES, Interface, JoySource, LiveGraph, live_loop

SETTLE_S = 0.5  # after the bag ends: let the zero command and the last states through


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
    parser.add_argument("--video", type=Path, help="record the run and render it to this MP4 afterwards")
    parser.add_argument("--video-fps", type=float, default=20.0, help="frames per second of --video (20)")
    parser.add_argument("--video-size", default="640x480", help="WIDTHxHEIGHT of --video (640x480)")
    parser.add_argument("--record", type=Path, help="the run's bag (default with --video: <video>_bag)")
    args = parser.parse_args(argv)
    if not re.fullmatch(r"\d+x\d+", args.video_size):
        parser.error(f"--video-size must be WIDTHxHEIGHT, e.g. 640x480; got {args.video_size!r}")
    if args.video is not None and args.record is None:
        args.record = args.video.with_name(args.video.stem + "_bag")
    return args


def render_command(bag: Path, video: Path, fps: float, size: str, python: str = sys.executable) -> list[str]:
    """The `render` tool as a subprocess (its own process: GL and ffmpeg stay out of the loop)."""
    return [python, "-m", "actionmap_teleop.cli.render", str(bag), "-o", str(video), "--fps", f"{fps:g}",
            "--size", size]


def run(args: argparse.Namespace) -> dict:
    """Run the graph until the bag ends (or the duration passes); return the summary."""
    from actionmap_teleop.ros.runner import freeze_startup_objects

    interface = Interface(args.map, args.model, args.allow_list, verify_model=not args.no_model_check)
    recording = {"interface": args.map, "source": "teleop"} if args.record else None
    specs = live_loop(interface, JoySource("bag", args.bag), hand_path=True, run_recorder=recording,
                      sim={"viewer": args.viewer})
    with LiveGraph(specs) as graph:
        recorder, player = graph["hand_path_recorder"], graph["joy_player"]
        freeze_startup_objects()
        graph.spin_until(lambda: player.finished, args.duration)
        graph.spin_for(SETTLE_S)
        summary = recorder.path.summary(interface=args.map)
        if args.plot:
            recorder.path.plot(args.plot, title=f"hand path, {args.map}")
            summary["plot"] = str(args.plot)
        if args.record:
            summary["messages"] = graph["run_recorder"].write(args.record)
            summary["record"] = str(args.record)
    if args.video:
        done = subprocess.run(render_command(args.record, args.video, args.video_fps, args.video_size))
        if done.returncode != 0:
            raise RuntimeError(f"rendering {args.video} failed (exit status {done.returncode}); "
                               f"the run's bag is {args.record}")
        summary["video"] = str(args.video)
    return summary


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
    if "record" in s:
        lines.append(f"bag: {s['record']} ({s['messages']} messages)")
    if "video" in s:
        lines.append(f"video: {s['video']}")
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
    except RuntimeError as err:
        print(f"teleop: {err}", file=sys.stderr)
        return 1
    print(format_summary(summary))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
