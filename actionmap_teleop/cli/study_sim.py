"""`study_sim`: the user study with simulated users, N trials per interface, in real time.

    study_sim [--trials N] [--interfaces mode_switching,scn,scn_loss,scl,ae,ae_loss]
              [--out DIR] [--seed S] [--time-limit S] [--model MAP=FILE] [--allow-list FILE]
              [--user PARAM=VALUE] [--domain-id D] [--namespace NS] [--dynamics] [--verbose]
              [--video] [--video-fps FPS] [--video-size WxH] [--robot R] [--lockstep]

Each trial runs the full live graph in this process (sim_user -> joy_input -> mapper, or
mode_switch -> sim_robot; gripper_button; task_monitor; the study recorder: see
actionmap_teleop.study.simulated), with the simulated user's strategy chosen by the
interface (mode switching: the mode-switching user; a learned map: the greedy user through
that same map file). Trial k of every interface uses seed S + k, so the interfaces see the
same noise draws. `--lockstep` runs each trial in lockstep (one Joy per sim tick, one
step per command: graph.live_loop), so a run does not depend on the machine's load, and
reports its times on the sim's clock. `--robot R` (default panda) runs every trial on another
arm (a bundled robot profile or a profile file; study.simulated.TrialSpec.robot) with that
arm's bundled maps (models/<robot>/: scn and ae) or `--model MAP=FILE` maps of that arm.
Writes to DIR:

    bags/<interface>_<k>/   the trial's rosbag2 bag (Joy, joint states, hand pose, mode, cup state,
                            the sim's status, task events, outcome)
    bags/<interface>_<k>.mp4  with --video: the trial rendered (the `render` tool, in its own
                            process, after the trial and before the next one starts)
    results.csv             one row per trial (sub-tasks, times, pour fractions, the user's log)
    table.md                success rate per sub-task with 95 % Wilson intervals, time to completion,
                            and a frame strip per interface (strips/<interface>.png; --no-strips: none)
    success_rates.png       the bar chart of those rates with their intervals

results.csv is rewritten after every trial, so an interrupted run keeps what it did.
A trial takes up to --time-limit + a few s of wall time (default 90 s).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import yaml


def parse_args(argv: list[str]) -> argparse.Namespace:
    from actionmap_teleop.study.simulated import INTERFACES

    parser = argparse.ArgumentParser(prog="study_sim", description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=3, help="trials per interface (default 3)")
    parser.add_argument("--interfaces", default=",".join(INTERFACES),
                        help=f"comma-separated, from {', '.join(INTERFACES)} (default: all)")
    parser.add_argument("--out", type=Path, default=Path("study_sim"), help="output folder")
    parser.add_argument("--seed", type=int, default=0, help="seed of trial 0 (trial k: seed + k)")
    parser.add_argument("--time-limit", type=float, default=90.0, help="s per trial for the user")
    parser.add_argument("--model", action="append", default=[], metavar="MAP=FILE",
                        help="a map file instead of the bundled one (repeatable), e.g. scn=my_scn.pt")
    parser.add_argument("--allow-list", help="trusted digests of --model files (manifest JSON or sha256sum)")
    parser.add_argument("--user", action="append", default=[], metavar="PARAM=VALUE",
                        help="a sim_user parameter (repeatable; YAML value), e.g. reaction_delay=0.3")
    parser.add_argument("--domain-id", type=int, help="ROS domain id of the trial graphs")
    parser.add_argument("--namespace", default="/",
                        help="ROS namespace of every trial's nodes, e.g. /left (default: the root, /)")
    parser.add_argument("--dynamics", action="store_true",
                        help="dynamic sim (sim_robot -p dynamics:=true): the arm follows commands with lag")
    parser.add_argument("--lockstep", action="store_true",
                        help="each trial in lockstep on the sim's clock (graph.live_loop): the same run on "
                             "any machine however loaded; times are the sim's")
    parser.add_argument("--robot", default="panda",
                        help="the arm: a bundled robot profile (panda, ur5, ur10, xarm7) or a profile file")
    parser.add_argument("--verbose", action="store_true", help="let the nodes log at INFO")
    parser.add_argument("--no-strips", action="store_true",
                        help="no frame strip per interface (strips/<interface>.png, linked from table.md)")
    parser.add_argument("--video", action="store_true", help="render every trial to an MP4 next to its bag")
    parser.add_argument("--video-fps", type=float, default=20.0, help="frames per second of --video (20)")
    parser.add_argument("--video-size", default="640x480", help="WIDTHxHEIGHT of --video (640x480)")
    args = parser.parse_args(argv)
    args.interfaces = [s.strip() for s in args.interfaces.split(",") if s.strip()]
    bad = [i for i in args.interfaces if i not in INTERFACES]
    if bad:
        parser.error(f"unknown interface(s) {', '.join(bad)}; expected {', '.join(INTERFACES)}")
    if args.trials < 1:
        parser.error("--trials must be at least 1")
    if not args.time_limit > 0:
        parser.error("--time-limit must be positive")
    from actionmap_teleop.graph import namespace_args

    try:
        namespace_args(args.namespace)
    except ValueError as err:
        parser.error(str(err))
    return args


def _pairs(pairs: list[str], what: str, parse=str) -> dict:
    out = {}
    for pair in pairs:
        name, sep, value = pair.partition("=")
        if not sep or not name:
            raise ValueError(f"{what} expects NAME=VALUE, got {pair!r}")
        out[name.strip()] = parse(value)
    return out


def _render(bag: Path, args: list[str], say) -> None:
    """The trial's bag through the `render` tool, as its own process (never in the trial's loop)."""
    cmd = [sys.executable, "-m", "actionmap_teleop.cli.render", str(bag), *args, "--quiet"]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"rendering {bag} failed: {done.stderr.strip()[-500:]}")
    say(done.stdout.strip())


def _strips(out: Path, rows: list[dict[str, str]], say) -> str:
    """A frame strip per interface, of its first full success (else its first trial): Markdown."""
    lines = []
    for interface in dict.fromkeys(r["interface"] for r in rows):
        trials = [r for r in rows if r["interface"] == interface and r["bag"]]
        if not trials:
            continue
        best = next((r for r in trials if r["outcome"] == "full"), trials[0])
        strip = Path("strips") / f"{interface}.png"
        (out / "strips").mkdir(exist_ok=True)
        _render(out / best["bag"], ["--no-video", "--strip", str(out / strip), "--strip-frames", "6",
                                    "--strip-size", "200x150"], say)
        lines.append(f"{interface}, trial {best['trial']} ({best['outcome']}):\n\n![{interface}]({strip})\n")
    return "\n## What each interface did (frame strips)\n\n" + "\n".join(lines) if lines else ""


def run(args: argparse.Namespace, say=print) -> list[dict[str, str]]:
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    from actionmap_teleop.study import sim_results as results
    from actionmap_teleop.study.simulated import TrialSpec, run_trial

    models = _pairs(args.model, "--model")
    user = _pairs(args.user, "--user", yaml.safe_load)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, str]] = []
    start = time.monotonic()
    for interface in args.interfaces:
        for k in range(args.trials):
            spec = TrialSpec(interface, args.seed + k, args.time_limit, models.get(interface),
                             args.allow_list, user, args.domain_id,
                             sim={"dynamics": True} if args.dynamics else {}, robot=args.robot,
                             lockstep=args.lockstep)
            bag = out / "bags" / f"{interface}_{k}"
            rec = run_trial(spec, bag, quiet=not args.verbose, namespace=args.namespace)
            row = results.trial_row(interface, k, spec.seed, rec.outcome, ended_by=rec.ended_by,
                                    progress=rec.progress, bag=str(Path(rec.bag).relative_to(out)) if rec.bag
                                    else "", elapsed_s=rec.elapsed_s)
            if args.video and rec.bag:
                _render(Path(rec.bag), ["-o", f"{rec.bag}.mp4", "--fps", f"{args.video_fps:g}",
                                        "--size", args.video_size], say)
            rows.append(row)
            results.write_rows(out / "results.csv", rows)
            done = [s for s in ("picked", "poured", "in_bin") if row[s] == "1"]
            say(f"{interface} trial {k} (seed {spec.seed}): {row['outcome']} "
                f"[{', '.join(done) or 'nothing'}] in {float(row['duration_s'] or 0):.1f} s "
                f"({rec.ended_by}; {time.monotonic() - start:.0f} s so far)")
    summary = results.summarise(rows)
    note = (f"Simulated users (actionmap_teleop.sim_user), {args.trials} trial(s) per interface, seeds "
            f"{args.seed}..{args.seed + args.trials - 1}, time limit {args.time_limit:g} s"
            + (f", user settings {user}" if user else "") + (", dynamic sim" if args.dynamics else "")
            + (f", robot {args.robot}" if args.robot != "panda" else "")
            + (", in lockstep (times on the sim's clock)" if args.lockstep else "") + ".")
    strips = "" if args.no_strips else _strips(out, rows, say)
    (out / "table.md").write_text(results.table_markdown(summary, note) + strips)
    results.bar_chart(summary, out / "success_rates.png",
                      f"simulated users: success per sub-task ({args.trials} trials each)")
    say(f"wrote {out / 'results.csv'}, {out / 'table.md'}, {out / 'success_rates.png'}")
    return rows


def main(argv: list[str] | None = None) -> int:
    try:
        args = parse_args(sys.argv[1:] if argv is None else argv)
        run(args)
    except KeyboardInterrupt:
        print("\nstudy_sim: interrupted; results.csv has the finished trials", file=sys.stderr)
        return 130
    except (ValueError, FileNotFoundError, KeyError, RuntimeError) as err:
        print(f"study_sim: {err}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
