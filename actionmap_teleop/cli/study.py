"""`study`: runs the user-study protocol with one participant (docs/METHOD.md §6).

    study --participant N [--study-dir study] [--seed S] [--joy joystick|bag|script|sim_user]
          [--joy-file FILE] [--participant-input FILE] [--trial-seconds S] [--resume]
          [--silence-limit S] [--start-wait S] [--show-schedule]
          [--clips [--clip-size WxH] [--clip-fps FPS]] [--robot R] [--namespace NS]
          [--view | --no-view] [--view-size WxH] [--view-fps FPS] [--view-screen N] [--view-display D]

Mode switching first, then the data-driven maps in the participant's balanced, randomised,
single-blind order (shown only as "interface A/B/C"); per interface two training and two
testing trials; a reset to the home pose at any time (type r + Enter; e + Enter ends a
trial early and offers to redo it); every trial recorded to a bag as it runs, with the task
monitor's events and outcome; a questionnaire (NASA-TLX, Likert) after each interface. Enter
starts a trial once the joystick is live; its clock starts when the stick moves; a run
without input (--start-wait, --silence-limit) is marked no_input and offered again. Results
go to STUDY_DIR/participant_<N>/ (see actionmap_teleop.study.layout; the nodes' ROS logs to
its ros.log). The session itself is actionmap_teleop.study.session;
each trial's graph comes from actionmap_teleop.graph (on `--robot R`'s arm, default panda, with
its bundled maps, models/<robot>/, unless --model gives one). `--joy sim_user` lets the simulated
participant (actionmap_teleop.sim_user) drive every trial: a dry run that does the task.

`--view` (on by default when there is a DISPLAY) opens the participant's window for the whole
session, in a process of its own (actionmap_teleop.study.view): the live arm from the trial's
topics, the blind label and the time left, nothing else; `--view-screen`/`--view-display` put
it on the participant's screen.

`--clips` prepares the session instead of running it: for each data-driven map of the
participant's schedule a short clip, STUDY_DIR/participant_<N>/clips/<label>.mp4, of what the
stick does with it (the stick pushed right, left, up and down in turn from the home pose, run
through the real graph in lockstep and rendered with the blind label only in the overlay);
the session then names the clip to show before that interface's first trial.

Exit status: 0 done (or the --show-schedule listing printed); 1 bad arguments, files or
a scripted trial that could not start; 2 usage; 3 stopped at a prompt (Ctrl-D, or q while
waiting for the joystick); 130 interrupted (Ctrl-C); 141 output pipe closed (`| head`).
Stopped and interrupted sessions continue with --resume (the trial that was running is run
again; its partial recording is kept as bag.interrupted<k>).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Callable
from pathlib import Path

EXIT_OK, EXIT_ERROR, EXIT_STOPPED, EXIT_INTERRUPTED, EXIT_BROKEN_PIPE = 0, 1, 3, 130, 141


def parse_args(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="study", description=__doc__.split("\n\n")[0])
    _protocol_options(parser)
    _graph_options(parser)
    _session_options(parser)
    _view_options(parser)
    args = parser.parse_args(argv)
    from actionmap_teleop.graph import namespace_args

    try:
        namespace_args(args.namespace)
    except ValueError as err:
        parser.error(str(err))
    return args


def _protocol_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--participant", type=int, required=True, help="participant id (1, 2, ...)")
    parser.add_argument(
        "--study-dir", type=Path, default=Path("study"), help="study folder (default: ./study)"
    )
    parser.add_argument("--seed", type=int, help="randomisation seed (default: config/study.yaml)")
    parser.add_argument("--maps", help="comma-separated data-driven maps (default: config/study.yaml)")
    parser.add_argument("--no-baseline", action="store_true", help="skip the mode-switching block")
    parser.add_argument("--training-trials", type=int, help="training trials per interface")
    parser.add_argument("--testing-trials", type=int, help="testing trials per interface")
    parser.add_argument("--trial-seconds", type=float, help="make every trial this long (dry runs, tests)")
    parser.add_argument("--silence-limit", type=float, metavar="S",
                        help="a trial whose joystick is silent this long is no_input (default 3 s)")
    parser.add_argument("--start-wait", type=float, metavar="S",
                        help="a trial whose stick does not move this long after 'go' is no_input (60 s)")


def _graph_options(parser: argparse.ArgumentParser) -> None:
    """The trial graph: maps, arm, joystick source, task monitor."""
    parser.add_argument(
        "--model",
        action="append",
        default=[],
        metavar="MAP=FILE",
        help="use this model file for a map (repeatable), e.g. scn=my_scn.pt",
    )
    parser.add_argument("--allow-list", help="trusted digests of --model files (manifest JSON or sha256sum)")
    parser.add_argument("--robot", default="panda",
                        help="the arm of every trial: a bundled robot profile (panda, ur5, ur10, xarm7) or a "
                        "profile file; its bundled maps (models/<robot>/) unless --model gives one")
    parser.add_argument(
        "--joy",
        choices=("joystick", "bag", "script", "sim_user"),
        default="joystick",
        help="joystick source (default: the live joystick; sim_user: the simulated participant)",
    )
    parser.add_argument("--joy-file", help="bag folder (--joy bag) or script file (--joy script)")
    parser.add_argument("--joy-dev", help="joystick device (--joy joystick), e.g. /dev/input/js0")
    parser.add_argument(
        "--task-monitor",
        choices=("internal", "external", "none"),
        default="internal",
        help="run the task monitor in this process, use one running elsewhere, or none",
    )


def _session_options(parser: argparse.ArgumentParser) -> None:
    """Who answers, resuming, the graphs' ROS domain and namespace; or a listing or clips instead."""
    parser.add_argument(
        "--participant-input",
        type=Path,
        help="scripted answers (YAML/JSON) instead of asking on the terminal",
    )
    parser.add_argument("--no-wait", action="store_true", help="do not wait for Enter before each trial")
    parser.add_argument("--resume", action="store_true", help="continue an interrupted session")
    parser.add_argument(
        "--show-schedule",
        action="store_true",
        help="print the schedule with the true interfaces (experimenter only) and exit",
    )
    parser.add_argument("--domain-id", type=int, help="ROS domain id of the trial graphs")
    parser.add_argument("--namespace", default="/",
                        help="ROS namespace of every trial's nodes and the view, e.g. /left (default: /)")
    parser.add_argument("--clips", action="store_true",
                        help="render a clip per data-driven map (what the stick does) and exit")
    parser.add_argument("--clip-size", default="480x360", help="WIDTHxHEIGHT of the clips (480x360)")
    parser.add_argument("--clip-fps", type=float, default=15.0, help="frames per second of the clips (15)")


def _view_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--view", action=argparse.BooleanOptionalAction, default=None,
                        help="open the participant view: the live arm, the blind label, the time left "
                             "(default: on when there is a DISPLAY)")
    parser.add_argument("--view-size", metavar="WxH", help="participant view size (config: 960x540)")
    parser.add_argument("--view-fps", type=float, metavar="FPS", help="its frame rate at most (config: 15)")
    parser.add_argument("--view-screen", type=int, metavar="N", help="the monitor to open it on (0)")
    parser.add_argument("--view-display", metavar="DISPLAY", help="its X display, e.g. :0.1")
    parser.add_argument("--view-fullscreen", action="store_true", help="fill that monitor")


CLIP_PUSH_S, CLIP_REST_S, CLIP_DEFLECTION = 1.5, 0.5, 0.7  # each direction: pushed, then released
CLIP_DIRECTIONS = ((1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0))  # right, left, up, down


def stick_tour(dt: float) -> list[tuple[int, list[float], list[int]]]:
    """Joy samples, one per sim tick: each direction pushed CLIP_PUSH_S, then released CLIP_REST_S."""
    samples, k = [], 0
    for x, y in CLIP_DIRECTIONS:
        for seconds, scale in ((CLIP_PUSH_S, CLIP_DEFLECTION), (CLIP_REST_S, 0.0)):
            for _ in range(round(seconds / dt)):
                samples.append((k * round(dt * 1e9), [scale * x, scale * y], []))
                k += 1
    return samples


def _quietly(run: Callable[[], object], log: Path) -> None:
    """Run with its output (teleop's summary, the nodes' ROS logs, progress bars) in `log`: they
    name the map, and the experimenter's screen may be seen by the participant."""
    import contextlib

    from actionmap_teleop.study.session import ros_logs_to

    with ros_logs_to(log), log.open("a") as out, contextlib.redirect_stdout(out):
        run()


def render_clips(args: argparse.Namespace, protocol) -> list[Path]:
    """The clip of each data-driven map of the participant's schedule (teleop --bag --video --label)."""
    import tempfile

    from actionmap_teleop.cli import teleop
    from actionmap_teleop.graph import LEARNED_MAPS
    from actionmap_teleop.ros.bag import write_joy_bag
    from actionmap_teleop.study.layout import participant_dir
    from actionmap_teleop.study.protocol import make_schedule

    schedule = make_schedule(args.participant, protocol)
    folder = participant_dir(args.study_dir, args.participant)
    models = _models(args.model)
    written = []
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / "stick_tour"
        write_joy_bag(bag, stick_tour(teleop.DT))
        for block in schedule.blocks():
            first = block[0]
            if first.interface not in LEARNED_MAPS:
                continue
            clip = folder.clip(first.label)
            clip.parent.mkdir(parents=True, exist_ok=True)
            argv = ["--map", first.interface, "--bag", str(bag), "--video", str(clip), "--label",
                    first.display_name, "--video-size", args.clip_size, "--video-fps", f"{args.clip_fps:g}",
                    "--record", str(Path(tmp) / f"{first.label}_bag")]
            if first.interface in models:
                argv += ["--model", models[first.interface]]
            if args.allow_list:
                argv += ["--allow-list", args.allow_list]
            argv += ["--robot", args.robot]
            _quietly(lambda argv=argv: teleop.run(teleop.parse_args(argv)), clip.parent / "clips.log")
            print(f"study: clip for {first.display_name}: {clip}", flush=True)
            written.append(clip)
    return written


def view_options(args: argparse.Namespace):
    """The participant view asked for (None: off); --view without a display is an error."""
    from actionmap_teleop.sim.render import parse_size
    from actionmap_teleop.study.view import ViewOptions, has_display

    options = ViewOptions(size=parse_size(args.view_size) if args.view_size else None, fps=args.view_fps,
                          screen=args.view_screen, display=args.view_display, fullscreen=args.view_fullscreen,
                          robot=getattr(args, "robot", None))
    if args.view is None and not has_display(options):
        print("study: no participant view: no display (DISPLAY unset); the participant sees the arm only "
              "with --view-display DISPLAY (--no-view: say nothing)", file=sys.stderr)
        return None
    if args.view is False:
        return None
    if not has_display(options):
        raise ValueError("--view needs a display: set DISPLAY or give --view-display (or use --no-view)")
    if options.fps is not None and not 1.0 <= options.fps <= 240.0:
        raise ValueError(f"--view-fps must be in 1..240, got {options.fps:g}")
    return options


def check_robot_maps(robot: str, maps, models: dict[str, str]) -> None:
    """The arm's profile loads and every map without --model is bundled for it (ValueError or
    FileNotFoundError naming the map and the way out, before any trial starts)."""
    from actionmap_teleop.resources import bundled_map_file
    from actionmap_teleop.robot.profile import load_profile

    name = load_profile(robot).name
    for kind in maps:
        if kind not in models:
            bundled_map_file(f"{kind}.pt", name)


def _models(pairs: list[str]) -> dict[str, str]:
    out = {}
    for pair in pairs:
        name, sep, path = pair.partition("=")
        if not sep or not name or not path:
            raise ValueError(f"--model expects MAP=FILE, got {pair!r}")
        out[name] = path
    return out


def main(argv: list[str] | None = None) -> int:
    from actionmap_teleop.study.session import install_interrupt_flag, interrupted

    args = parse_args(sys.argv[1:] if argv is None else argv)
    install_interrupt_flag()
    try:
        return _main(args)
    except BrokenPipeError:  # `study --show-schedule | head`: the reader has gone; so do we
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # Python's flush at exit must not fail again
        os.close(devnull)
        return EXIT_BROKEN_PIPE
    except (KeyboardInterrupt, Exception):
        if not interrupted():
            raise
        # A Ctrl-C during the clean-up, or one that landed inside an rclpy call and surfaced as
        # that call's error (RuntimeError 'Unable to convert call argument'): still a Ctrl-C.
        print("\nstudy: interrupted; continue later with --resume", file=sys.stderr)
        return EXIT_INTERRUPTED


def _main(args: argparse.Namespace) -> int:
    from actionmap_teleop.study.session import (
        SessionStoppedError,
        TrialNotReadyError,
        protocol_from_config,
        run_session,
    )

    try:
        protocol = protocol_from_config(
            seed=args.seed,
            maps=args.maps.split(",") if args.maps else None,
            baseline="" if args.no_baseline else None,
            training_trials=args.training_trials,
            testing_trials=args.testing_trials,
        )
        check_robot_maps(args.robot, protocol.maps, _models(args.model))
        if args.clips:
            try:
                render_clips(args, protocol)
            except RuntimeError as err:
                print(f"study: {err}", file=sys.stderr)
                return EXIT_ERROR
            return EXIT_OK
        if args.show_schedule:
            _show_schedule(args, protocol)
            return EXIT_OK
        result = run_session(session_options(args, protocol))
    except KeyboardInterrupt:
        print("\nstudy: interrupted; continue later with --resume", file=sys.stderr)
        return EXIT_INTERRUPTED
    except SessionStoppedError as err:
        print(f"\nstudy: stopped ({err}); continue later with --resume", file=sys.stderr)
        return EXIT_STOPPED
    except (ValueError, FileNotFoundError, FileExistsError, KeyError, TrialNotReadyError) as err:
        print(f"study: {err}", file=sys.stderr)
        return EXIT_ERROR
    print(f"study: participant {args.participant} done: {result.folder.root}")
    return EXIT_OK


def _show_schedule(args: argparse.Namespace, protocol) -> None:
    """The participant's schedule with the true interfaces (for the experimenter only)."""
    from actionmap_teleop.study.protocol import make_schedule

    schedule = make_schedule(args.participant, protocol)
    print(json.dumps(schedule.to_json()["blind"]), " order:", " -> ".join(schedule.order))
    for t in schedule.trials:
        print(
            f"{t.number:2d}  {t.display_name:15s} {t.interface:15s} {t.phase:8s} {t.duration_s:g} s"
        )
    sys.stdout.flush()


def session_options(args: argparse.Namespace, protocol):
    """The session's options from the command line."""
    from actionmap_teleop.study.questionnaire import ScriptedInput
    from actionmap_teleop.study.session import SessionOptions

    return SessionOptions(
        study_dir=args.study_dir,
        participant=args.participant,
        protocol=protocol,
        trial_seconds=args.trial_seconds,
        joy=args.joy,
        joy_file=args.joy_file,
        joy_dev=args.joy_dev,
        task_monitor=args.task_monitor,
        models=_models(args.model),
        allow_list=args.allow_list,
        scripted=ScriptedInput.load(args.participant_input) if args.participant_input else None,
        wait_for_enter=not args.no_wait and args.participant_input is None,
        resume=args.resume,
        domain_id=args.domain_id,
        namespace=args.namespace,
        robot=args.robot,
        view=view_options(args),
        study_overrides={k: v for k, v in (("silence_limit_s", args.silence_limit),
                                           ("start_wait_s", args.start_wait)) if v is not None},
    )
