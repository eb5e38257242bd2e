"""`render`: replay a recorded run through the MuJoCo scene into an MP4 (and a frame strip).

    render BAG [-o OUT.mp4] [--fps 20] [--size 640x480] [--strip PNG] [--strip-frames 6]
           [--strip-size 480x360] [--no-video] [--interface NAME] [--no-overlay] [--robot R]

BAG is a rosbag2 bag of `teleop --video`, `study`, `study_sim` or `record_demo`: its
/joint_states drive the arm, and /cup_state, /joy or /action, /mode_switch/mode,
/sim_robot/status, /gripper/command and /task/events, where present, the cup and the
overlay (see actionmap_teleop.sim.run_log). The arm drawn is the one the bag's /run_info
names (`teleop --robot ur5` records "robot": "ur5"; a bag that names none: the Panda), in the
scene placed for it; `--robot` overrides it. The video goes to OUT (default: BAG.mp4 next
to the bag). The off-screen GL backend is chosen automatically (EGL, then OSMesa; a
MUJOCO_GL you set is used as is). Runs after the run, in its own process: never in a
control loop. Prints the frames rendered per second at the end.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def parse_args(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="render", description=__doc__.split("\n\n")[0])
    parser.add_argument("bag", type=Path, help="the run's rosbag2 bag folder")
    parser.add_argument("-o", "--out", type=Path, help="the MP4 to write (default: BAG.mp4)")
    parser.add_argument("--fps", type=float, default=20.0, help="frames per second of run time (default 20)")
    parser.add_argument("--size", default="640x480", help="video size WIDTHxHEIGHT (default 640x480)")
    parser.add_argument("--strip", type=Path, help="also write a PNG of --strip-frames frames side by side")
    parser.add_argument("--strip-frames", type=int, default=6, help="frames in the strip (default 6)")
    parser.add_argument("--strip-size", default="480x360", help="size of each strip frame (default 480x360)")
    parser.add_argument("--no-video", action="store_true", help="only the strip")
    parser.add_argument("--interface", help="the name shown in the overlay (default: the bag's run info)")
    parser.add_argument("--robot", help="the arm to draw: a bundled robot profile or a profile file "
                        "(default: the bag's run info, else panda)")
    parser.add_argument("--no-overlay", action="store_true", help="the scene only, no text")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    if not args.fps > 0:
        parser.error("--fps must be positive")
    if args.no_video and not args.strip:
        parser.error("--no-video needs --strip")
    if args.out is None:
        args.out = args.bag.with_name(args.bag.name + ".mp4")
    return args


def run(args: argparse.Namespace, say=print) -> dict:
    from actionmap_teleop.sim.gl_backend import choose_backend

    backend = choose_backend()  # sets MUJOCO_GL: before anything imports mujoco
    from tqdm import tqdm

    from actionmap_teleop.sim.render import parse_size, render_strip, render_video, run_robot
    from actionmap_teleop.sim.run_log import load_run

    size, strip_size = parse_size(args.size), parse_size(args.strip_size)
    recorded = load_run(args.bag)
    if args.interface:
        recorded.info["interface"] = args.interface
    robot = args.robot or run_robot(recorded)
    result: dict = {"backend": backend, "duration_s": recorded.duration, "robot": robot}
    overlay = not args.no_overlay
    if not args.no_video:
        def bar(times):
            return tqdm(times, desc=f"render {args.out.name}", unit="frame", disable=args.quiet,
                        file=sys.stderr)

        stats = render_video(recorded, args.out, args.fps, size, overlay=overlay, progress=bar, robot=robot)
        result.update(video=str(args.out), frames=stats.frames, render_fps=stats.fps)
        say(f"render: {args.out}: {stats.frames} frames at {size[0]}x{size[1]}, {args.fps:g} fps "
            f"({recorded.duration:.1f} s of run); rendered {stats.fps:.1f} frames/s with {backend}")
    if args.strip:
        stats = render_strip(recorded, args.strip, args.strip_frames, strip_size, overlay=overlay,
                             robot=robot)
        result["strip"] = str(args.strip)
        say(f"render: {args.strip}: {stats.frames} frames of {strip_size[0]}x{strip_size[1]} side by side")
    return result


def main(argv: list[str] | None = None) -> int:
    args = parse_args(sys.argv[1:] if argv is None else argv)
    from actionmap_teleop.sim.gl_backend import RenderBackendError

    try:
        run(args)
    except KeyboardInterrupt:
        return 130
    except RenderBackendError as err:
        print(f"render: {err}", file=sys.stderr)
        return 2
    except (ValueError, FileNotFoundError) as err:
        print(f"render: {err}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
