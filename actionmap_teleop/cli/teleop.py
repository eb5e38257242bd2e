"""`teleop`: the whole live loop in one process (ROS 2 launch is not on PyPI).

    teleop [--map scn|scn_loss|scl|ae|ae_loss|mode_switching] [--model FILE] [--allow-list FILE]
           [--no-model-check] [--user bag|sim] [--seed N] [--bag DIR] [--wall-clock]
           [--duration S] [--plot PNG] [--viewer] [--dynamics] [--video MP4] [--video-fps FPS]
           [--video-size WxH] [--record DIR] [--label NAME] [--robot R] [--namespace NS]

Starts the sim robot, the chosen interface (joy_input + mapper for a learned map, or
mode_switch), the gripper button, the task monitor and a joystick source on one executor,
starts the monitor's trial (the cup task: pick, pour, bin) and lets the source drive:
- `--user bag` (default): a Joy bag, by default the bundled recording bags/demo_joy,
  replayed open loop in lockstep (graph.live_loop: one Joy per sim tick, one step per
  command), so the bundled recording, a lockstep run of the simulated user
  (scripts/record_demo_joy_bag.py), replays to the very run it came from on any machine
  however loaded. `--wall-clock`: the sim on its clock, the bag by the clock;
- `--user sim`: the simulated user (sim_user) drives the interface live, closed loop,
  with the strategy and map file study_sim gives it (`--seed`).
Headless, it runs until the source is done and the cup has settled (or the task monitor
ends the trial: the cup in the bin, or `--duration` passes), then prints a summary
(distance the hand travelled, modes used, final pose), the task's outcome (picked /
poured / in the bin, with the seconds from the start) and how long the motion nodes held
a joint-limit or collision status, and writes a PNG of the hand path. `--video` records the
run (joint states, cup, /joy and /action, mode, the sim's status) to a bag (`--record`,
default next to the video: `<video>_bag/`) and, once the loop has ended, renders it to the
MP4 with the `render` tool in its own process (actionmap_teleop.cli.render): never inside
the control loop. `--dynamics` runs the sim in dynamic mode (`sim_robot -p dynamics:=true`:
the arm follows the commands through its joint velocity servos, with lag) and the summary
adds the largest tracking error of the trial.

`--robot R` (default panda) runs every node on another arm of the bundled profiles
(config/robots/: ur5, ur10, xarm7) or a profile file: the sim, the interface, the gripper
button and the simulated user (graph.live_loop's `robot`); the run's bag names it, so the
video shows that arm. Each arm has its own bundled maps (models/<robot>/: scn, ae) and
recording (bags/demo_joy_<robot>, its simulated user with its SCN map), so `teleop --robot
ur5 --map scn` replays the UR5's demo as `make demo` replays the Panda's. A map of another
arm is refused by the mapper in one line; an arm with no bundled recording (a profile file of
your own) needs `--user sim` or `--bag DIR`.

`--namespace /left` puts every node of the loop in /left (graph.LiveGraph's `namespace`): its
topics and services are /left/joy, /left/joint_states, ..., so a second `teleop --namespace
/right` runs another arm beside it on the same ROS domain.

Safety defaults: DDS discovery stays on this machine (ROS_AUTOMATIC_DISCOVERY_RANGE=
LOCALHOST unless the user set it), and a map file is loaded only if its SHA-256 is in the
bundled models/MANIFEST.json or in `--allow-list` (`--no-model-check`: development only).
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from actionmap_teleop.graph import (
    INTERFACES,
    PANDA,
    Interface,
    JoySource,
    LiveGraph,
    live_loop,
    namespace_args,
    sim_tick_s,
)
from actionmap_teleop.resources import bundled_demo_bag
from actionmap_teleop.robot.profile import load_profile
from actionmap_teleop.status_codes import StatusCode
from actionmap_teleop.study.simulated import TrialSpec, sim_times, user_overrides

SETTLE_S = 2.0  # after the source is done: a released cup falls, the monitor sees it land
START_S = 5.0  # wait this long for the task monitor's services
USERS = ("bag", "sim")
SAFETY_CODES = (StatusCode.JOINT_LIMIT, StatusCode.COLLISION_REFUSED)
DT = sim_tick_s()  # one sim step: a lockstep run's time per joint state


def parse_args(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="teleop", description=__doc__.split("\n\n")[0])
    parser.add_argument("--map", choices=INTERFACES, default="scn", help="interface (default: scn)")
    parser.add_argument("--model", help="a TorchScript map file instead of the bundled one")
    parser.add_argument("--allow-list", help="trusted model digests (manifest JSON or sha256sum lines)")
    parser.add_argument("--no-model-check", action="store_true",
                        help="load the model without checking its SHA-256 (development only)")
    parser.add_argument("--user", choices=USERS, default="bag",
                        help="who drives: a Joy bag (default) or the simulated user (sim)")
    parser.add_argument("--seed", type=int, default=0, help="--user sim: the simulated user's seed (0)")
    parser.add_argument("--bag", help="Joy bag to play (default: the bundled recording)")
    parser.add_argument("--wall-clock", action="store_true",
                        help="run the sim on its clock and the bag by the clock (not in lockstep)")
    parser.add_argument("--duration", type=float, default=120.0, help="stop after this many seconds")
    parser.add_argument("--plot", type=Path, help="write the hand path to this PNG")
    parser.add_argument("--viewer", action="store_true", help="open MuJoCo's passive viewer")
    parser.add_argument("--dynamics", action="store_true",
                        help="dynamic sim: the arm follows commands through its velocity servos (with lag)")
    parser.add_argument("--shaper", action=argparse.BooleanOptionalAction, default=None,
                        help="the command shaper (acceleration and jerk limits) on or off "
                        "(default: off in lockstep, which replays runs recorded without it; on otherwise)")
    parser.add_argument("--video", type=Path, help="record the run and render it to this MP4 afterwards")
    parser.add_argument("--video-fps", type=float, default=20.0, help="frames per second of --video (20)")
    parser.add_argument("--video-size", default="640x480", help="WIDTHxHEIGHT of --video (640x480)")
    parser.add_argument("--record", type=Path, help="the run's bag (default with --video: <video>_bag)")
    parser.add_argument("--robot", default=PANDA,
                        help="the arm: a bundled robot profile (panda, ur5, ur10, xarm7) or a profile file "
                        "(default: panda)")
    parser.add_argument("--label", help="the name the recording and video show instead of the interface "
                        "(a blind label: `study --clips`)")
    parser.add_argument("--namespace", default="/",
                        help="ROS namespace of every node, e.g. /left (default: the root, /)")
    args = parser.parse_args(argv)
    try:
        namespace_args(args.namespace)
    except ValueError as err:
        parser.error(str(err))
    if not re.fullmatch(r"\d+x\d+", args.video_size):
        parser.error(f"--video-size must be WIDTHxHEIGHT, e.g. 640x480; got {args.video_size!r}")
    if args.user == "sim" and (args.bag or args.wall_clock):
        parser.error("--bag and --wall-clock are for --user bag")
    if args.video is not None and args.record is None:
        args.record = args.video.with_name(args.video.stem + "_bag")
    return args


def lockstep(args: argparse.Namespace) -> bool:
    """A bag replays in lockstep unless --wall-clock."""
    return args.user == "bag" and not args.wall_clock


def sim_overrides(args: argparse.Namespace) -> dict:
    """The sim robot's parameters: the viewer, and dynamic mode when asked for."""
    return {"viewer": args.viewer, **({"dynamics": True} if args.dynamics else {})}


def joy_source(args: argparse.Namespace) -> JoySource:
    """The bag player or the simulated user."""
    if args.user == "sim":
        user = user_overrides(TrialSpec(args.map, args.seed, time_limit=args.duration, model=args.model,
                                        allow_list=args.allow_list))
        if args.no_model_check:
            user["verify_model"] = False
        return JoySource("sim_user", overrides=user)
    return JoySource("bag", args.bag or arm_demo_bag(args))  # in lockstep live_loop paces it


def arm_demo_bag(args: argparse.Namespace) -> str | None:
    """The bundled recording of another arm (bags/demo_joy_<robot>); None: the joy_player's own
    default, the Panda's bags/demo_joy, or no recording for this arm (check_bag_robot says so)."""
    if args.robot == PANDA:
        return None
    try:
        return str(bundled_demo_bag(load_profile(args.robot).name))
    except FileNotFoundError:
        return None


def check_bag_robot(args: argparse.Namespace) -> None:
    """Each bundled recording is one arm's stick through that arm's map: refuse the Panda's elsewhere."""
    if args.user == "bag" and not args.bag and args.robot != PANDA:
        bundled_demo_bag(load_profile(args.robot).name)  # FileNotFoundError naming --user sim and --bag


def render_command(bag: Path, video: Path, fps: float, size: str, python: str = sys.executable) -> list[str]:
    """The `render` tool as a subprocess (its own process: GL and ffmpeg stay out of the loop)."""
    return [python, "-m", "actionmap_teleop.cli.render", str(bag), "-o", str(video), "--fps", f"{fps:g}",
            "--size", size]


def _source_done(graph: LiveGraph, args: argparse.Namespace) -> bool:
    if args.user == "sim":
        return graph["sim_user"].user.finished
    return graph["joy_player"].finished


def run(args: argparse.Namespace) -> dict:
    """Run the graph until the task ends, or the source is done and the cup settled; the summary."""
    from actionmap_teleop.ros.runner import freeze_startup_objects

    interface = Interface(args.map, args.model, args.allow_list, verify_model=not args.no_model_check)
    recording = ({"interface": args.label or args.map, "source": "teleop", "robot": args.robot}
                 if args.record else None)
    if recording is not None and lockstep(args):
        recording["tick_s"] = DT  # render plays it on the sim's clock (sim.run_log)
    joy = joy_source(args)
    source = [spec.name for spec in joy.nodes()]
    specs = live_loop(interface, joy, gripper=True, task_monitor=True, hand_path=True,
                      run_recorder=recording, trial_watch=True, sim=sim_overrides(args),
                      lockstep=lockstep(args), shaper=args.shaper, robot=args.robot)
    with LiveGraph(specs, hold=source, namespace=args.namespace) as graph:
        check_bag_robot(args)  # once the graph is built: the mapper's refusal of a Panda map comes first
        recorder, watch = graph["hand_path_recorder"], graph["trial_watch"]
        freeze_startup_objects()
        graph.discover()
        if not graph.spin_until(watch.monitor_available, START_S):
            raise RuntimeError(f"the task monitor's services did not appear within {START_S:g} s")
        watch.request_start()  # the monitor's trial starts now (and resets the robot)
        graph.spin_for(0.1)
        for name in source:
            graph.start(name)  # the recording (or the user's clock) starts with the trial
        start, done_at = time.monotonic(), None
        while time.monotonic() - start < args.duration and watch.outcome is None:
            graph.spin_once(0.01)
            if done_at is None and _source_done(graph, args):
                done_at = time.monotonic()
            # In lockstep the sim stops with the source: the recording holds its own settling.
            if done_at is not None and time.monotonic() - done_at > (0.0 if lockstep(args) else SETTLE_S):
                break
        if watch.outcome is None and watch.request_end():
            graph.spin_until(lambda: watch.outcome is not None, 3.0)
        graph.spin_for(0.2)  # the zero command and the last states
        watch.tally.close(watch.now())
        summary = recorder.path.summary(interface=args.map)
        summary.update(user=args.user, robot=args.robot, wall_s=time.monotonic() - start,
                       outcome=watch.outcome, status=watch.tally.summary(),
                       safety={code.name: watch.tally.total(code) for code in SAFETY_CODES})
        if args.user == "sim":
            summary["seed"] = args.seed
        if args.dynamics:  # since the trial's reset
            summary["tracking_error_max"] = graph["sim_robot"].tracking_error_max
        if lockstep(args) and watch.outcome is not None:
            summary.update(sim_times(recorder.path.times, watch.outcome, DT))
        if args.plot:
            recorder.path.plot(args.plot, title=f"hand path, {args.label or args.map}")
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


def format_outcome(outcome: dict | None, sim: dict | None = None) -> list[str]:
    """The task monitor's outcome: the grade, then each sub-task with its time from the start
    (the sim's time for a lockstep run, `sim`: sim_times)."""
    if outcome is None:
        return ["task: no outcome (is the task monitor running?)"]
    grade = {"full": "full success", "partial": "partial success", "failure": "failure"}
    took = (f"{sim['sim_s']:.1f} s of sim time in {outcome['duration']:.1f} s" if sim
            else f"{outcome['duration']:.1f} s")
    lines = [f"task: {grade.get(outcome['outcome'], outcome['outcome'])} "
             f"({took}, ended by {outcome['reason']})"]
    subtasks = outcome.get("subtasks", {})
    times = sim["sim_times"] if sim else outcome.get("times", {})
    labels = {"picked": "picked", "poured": "poured", "in_bin": "in bin"}
    for key, label in labels.items():
        t = times.get(key)
        done = f"yes at {t:.1f} s" if subtasks.get(key) and t is not None else "no"
        extra = ""
        if key == "poured":
            extra = (f" ({100 * outcome.get('pour_fraction', 0.0):.0f} % in the container, "
                     f"{100 * outcome.get('spilled_fraction', 0.0):.0f} % spilled)")
        lines.append(f"  {label}: {done}{extra}")
    if outcome.get("resets"):
        lines.append(f"  resets: {outcome['resets']}")
    return lines


def format_status(s: dict) -> list[str]:
    """Joint-limit and collision time of the motion nodes, and the other non-OK codes they held."""
    safety = s.get("safety", {})
    limit_s, limit_n = safety.get("JOINT_LIMIT", (0.0, 0))
    refused_s, refused_n = safety.get("COLLISION_REFUSED", (0.0, 0))
    lines = [f"joint limit: {limit_s:.1f} s ({limit_n}x); "
             f"collisions refused: {refused_s:.1f} s ({refused_n}x)"]
    others = [f"{node.lstrip('/')} {code} {v['s']:.1f} s ({v['n']}x)"
              for node, codes in s.get("status", {}).items() for code, v in codes.items()
              if code not in ("OK", *(c.name for c in SAFETY_CODES))]
    if others:
        lines.append("other status: " + ", ".join(others))
    return lines


def format_summary(s: dict) -> str:
    p, rpy = np.asarray(s["final_position"]), np.degrees(s["final_rpy"])
    who = "the bag" if s.get("user", "bag") == "bag" else f"the simulated user (seed {s.get('seed', 0)})"
    on = f" on {s['robot']}" if s.get("robot", PANDA) != PANDA else ""  # the Panda's output as it was
    lines = [
        f"interface: {s['interface']}, driven by {who}{on}",
        f"duration: {s['duration_s']:.1f} s of wall time, {s['samples']} hand poses",
        f"hand travelled: {s['distance_m']:.3f} m",
        f"modes used: {', '.join(s['modes']) if s['modes'] else '-'}",
        f"final hand position: x={p[0]:.3f} y={p[1]:.3f} z={p[2]:.3f} m",
        f"final hand rpy: {rpy[0]:.1f} {rpy[1]:.1f} {rpy[2]:.1f} deg",
    ]
    if "outcome" in s:
        lines += format_outcome(s["outcome"], s if "sim_s" in s else None)
    if "safety" in s:
        lines += format_status(s)
    if "tracking_error_max" in s:
        lines.append(f"dynamic sim: largest tracking error {s['tracking_error_max']:.3f} rad/s")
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
