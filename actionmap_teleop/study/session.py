"""Running a participant's session: one live graph per trial, a terminal UI, the questionnaires.

Each trial gets a fresh graph in its own rclpy context, from actionmap_teleop.graph like
`teleop`'s: the sim robot (so every trial starts at the home pose with the scene as
configured), the trial's interface (mode_switch, or joy_input + mapper with the map's
model), the joystick source, the task monitor (when this process runs it) and the
`StudyNode` recorder. A trial ends when its
time is up, when the experimenter types `e`, or when the task monitor publishes an
outcome on its own (it judged the trial over); otherwise the monitor's end-trial service
is called and its outcome awaited. The recording is then written to the trial's bag and
the outcome to outcomes.csv, so an interrupted session loses at most the current trial
(`--resume` continues after the last completed trial and questionnaire).

Single-blind: everything this module prints names the blind label only, and the graph's
nodes log at WARN so start-up lines ("loaded SCN map ...") do not reveal the map.
"""

from __future__ import annotations

import select
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from actionmap_teleop.graph import (
    Interface,
    JoySource,
    LiveGraph,
    NodeSpec,
    keep_discovery_local,
    live_loop,
    quiet_loggers,
)
from actionmap_teleop.resources import config_file
from actionmap_teleop.ros.messages import parse_json_message
from actionmap_teleop.ros.params import load_yaml_parameters
from actionmap_teleop.study.layout import (
    ParticipantDir,
    append_outcome,
    outcome_row,
    participant_dir,
    read_outcomes,
    write_trial_record,
)
from actionmap_teleop.study.protocol import (
    ProtocolConfig,
    Schedule,
    Trial,
    load_schedule,
    make_schedule,
    save_schedule,
    with_trial_seconds,
)
from actionmap_teleop.study.questionnaire import (
    ScriptedInput,
    append_response,
    ask,
    make_response,
    read_responses,
)


def protocol_from_config(
    *,
    seed: int | None = None,
    maps: list[str] | None = None,
    baseline: str | None = None,
    training_trials: int | None = None,
    testing_trials: int | None = None,
) -> ProtocolConfig:
    """config/study.yaml's protocol, with the given values replacing its own."""
    params = load_yaml_parameters(config_file("study.yaml"), "study")
    for key, value in (
        ("seed", seed),
        ("maps", maps),
        ("baseline", baseline),
        ("training_trials", training_trials),
        ("testing_trials", testing_trials),
    ):
        if value is not None:
            params[key] = value
    return ProtocolConfig.from_params(params)


@dataclass
class SessionOptions:
    study_dir: Path
    participant: int
    protocol: ProtocolConfig
    trial_seconds: float | None = None  # every trial this long (dry runs, tests)
    joy: str = "joystick"  # joystick | bag | script
    joy_file: str | None = None  # bag folder or script file
    joy_dev: str | None = None
    task_monitor: str = "internal"  # internal | external | none
    models: dict[str, str] = field(default_factory=dict)  # map -> model file
    allow_list: str | None = None  # trusted model digests for models outside the bundled manifest
    scripted: ScriptedInput | None = None  # answers (and resets) instead of a person
    wait_for_enter: bool = True
    resume: bool = False
    domain_id: int | None = None
    study_overrides: dict[str, Any] = field(default_factory=dict)  # StudyNode parameters
    quiet_graph: bool = True  # graph nodes log at WARN (blinding)


@dataclass
class TrialResult:
    trial: Trial
    row: dict[str, str]
    outcome: dict[str, Any] | None
    messages: int
    events: list[dict[str, Any]]


@dataclass
class SessionResult:
    folder: ParticipantDir
    schedule: Schedule
    trials: list[TrialResult]
    responses: list


# --- terminal UI ---------------------------------------------------------------------------------


def _clock(seconds: float) -> str:
    s = max(0, int(seconds + 0.999))
    return f"{s // 60:02d}:{s % 60:02d}"


def describe_event(event: dict[str, Any]) -> str:
    for key in ("event", "type", "name"):
        if isinstance(event.get(key), str):
            return event[key]
    return ", ".join(f"{k}={v}" for k, v in list(event.items())[:2])


def format_status(
    trial: Trial, block_size: int, remaining_s: float, resets: int, last_event: str = ""
) -> str:
    """The countdown line: only the blind label, never the true interface."""
    parts = [
        trial.display_name,
        f"trial {trial.index_in_block}/{block_size} ({trial.phase})",
        f"{_clock(remaining_s)} left",
        f"resets {resets}",
    ]
    if last_event:
        parts.append(f"last: {last_event}")
    return " | ".join(parts)


class TerminalUI:
    """Plain-text UI: a countdown line rewritten in place on a terminal, periodic lines otherwise."""

    def __init__(self, out: TextIO | None = None, log_every_s: float = 5.0) -> None:
        self.out = out or sys.stdout
        self.tty = bool(getattr(self.out, "isatty", lambda: False)())
        self.log_every_s = log_every_s
        self._status_open = False
        self._last_log = -1e9

    def say(self, text: str = "") -> None:
        self.end_status()
        self.out.write(text + "\n")
        self.out.flush()

    def status(self, text: str, force: bool = False) -> None:
        if self.tty:
            self.out.write("\r\x1b[2K" + text)
            self._status_open = True
        elif force or time.monotonic() - self._last_log >= self.log_every_s:
            self.out.write(text + "\n")
            self._last_log = time.monotonic()
        self.out.flush()

    def end_status(self) -> None:
        if self._status_open:
            self.out.write("\n")
            self._status_open = False


def _stdin_command(stream: TextIO) -> str | None:
    """A line typed on the terminal, if one is waiting (never blocks)."""
    try:
        ready, _, _ = select.select([stream], [], [], 0)
    except (ValueError, OSError, TypeError):  # no real file behind it (tests, closed stdin)
        return None
    if not ready:
        return None
    line = stream.readline()
    return line.strip().lower() if line else None


# --- the trial graph -----------------------------------------------------------------------------


def trial_graph(opts: SessionOptions, trial: Trial) -> list[NodeSpec]:
    """The trial's nodes: the live loop with the study's recorder and (internal) the task monitor."""
    interface = Interface(trial.interface, opts.models.get(trial.interface), opts.allow_list)
    if opts.joy not in ("joystick", "bag", "script"):
        raise ValueError(f"unknown joystick source {opts.joy!r} (joystick, bag or script)")
    # A recording starts once the interface and the recorder listen, and goes round again.
    replay = opts.joy != "joystick"
    joy = JoySource(opts.joy, opts.joy_file, opts.joy_dev, loop=replay,
                    wait_for_subscribers=2 if replay else 0)
    return live_loop(interface, joy, task_monitor=opts.task_monitor == "internal",
                     recorder=opts.study_overrides)


def _spare_path(path: Path) -> Path:
    k = 1
    while path.with_name(f"{path.name}.incomplete{k}").exists():
        k += 1
    return path.with_name(f"{path.name}.incomplete{k}")


def run_trial(
    opts: SessionOptions,
    folder: ParticipantDir,
    schedule: Schedule,
    trial: Trial,
    ui: TerminalUI,
    interactive_stdin: TextIO | None,
) -> TrialResult:
    from actionmap_teleop.joy.bag import write_messages

    block_size = sum(1 for t in schedule.trials if t.block == trial.block)
    scripted_resets = opts.scripted.resets_for(trial.number) if opts.scripted else []
    ended_by, outcome, response_text = "time", None, ""
    with LiveGraph(trial_graph(opts, trial), domain_id=opts.domain_id) as graph:
        study = graph["study"]
        graph.discover()
        if opts.task_monitor != "none":
            timeout = study.params["service_timeout"]
            if not graph.spin_until(study.monitor_available, timeout):
                ui.say(
                    f"  (no task monitor at {study.params['end_trial_service']}: "
                    "the trial is recorded without an outcome)"
                )
        ui.say(f"{trial.display_name}, trial {trial.index_in_block}/{block_size} ({trial.phase}): go!")
        study.start()
        if opts.task_monitor != "none" and not study.request_start():
            ui.say(
                f"  (the task monitor offers no {study.params['reset_trial_service']}: "
                "it scores from its own start)"
            )
        start = time.monotonic()
        elapsed = 0.0
        while elapsed < trial.duration_s:
            graph.spin_once(0.02)
            elapsed = time.monotonic() - start
            while scripted_resets and elapsed >= scripted_resets[0]:
                scripted_resets.pop(0)
                study.request_reset()
            command = _stdin_command(interactive_stdin) if interactive_stdin is not None else None
            if command == "r" and study.request_reset():
                ui.say("  reset: back to the home pose")
            elif command == "e":
                ended_by = "experimenter"
                break
            if study.outcome is not None:  # the monitor ended the trial itself
                ended_by = "task"
                break
            last = describe_event(study.events[-1]) if study.events else ""
            ui.status(format_status(trial, block_size, trial.duration_s - elapsed, study.resets, last))
        elapsed = min(time.monotonic() - start, trial.duration_s) if ended_by == "time" else elapsed
        ui.status(format_status(trial, block_size, trial.duration_s - elapsed, study.resets), force=True)
        ui.end_status()
        if study.outcome is None and opts.task_monitor != "none":
            future = study.request_end()
            if future is not None:
                graph.spin_until(lambda: study.outcome is not None, study.params["outcome_timeout"])
                if future.done() and future.result() is not None:
                    response_text = future.result().message
        outcome = study.outcome
        if outcome is None and response_text:  # a monitor may answer with the outcome itself
            doc = parse_json_message(response_text)
            outcome = doc if doc is not None and "outcome" in doc else None
        messages, events, resets = study.stop(), list(study.events), study.resets

    bag = folder.bag(trial)
    bag.parent.mkdir(parents=True, exist_ok=True)
    if bag.exists():  # left by an interrupted run of this trial: keep it, out of the way
        bag.rename(_spare_path(bag))
    count = write_messages(bag, messages) if messages else 0
    if not messages:
        bag.mkdir()  # an empty trial folder says "nothing was received", the row says the rest
    row = outcome_row(
        schedule.participant,
        trial,
        outcome,
        elapsed_s=elapsed,
        ended_by=ended_by,
        study_resets=resets,
        bag=str(bag.relative_to(folder.root)) if count else "",
    )
    write_trial_record(
        folder.trial_dir(trial) / "trial.json",
        {
            "trial": trial.__dict__,
            "elapsed_s": elapsed,
            "ended_by": ended_by,
            "outcome": outcome,
            "study_resets": resets,
            "messages": count,
            "events": events,
            "end_trial_response": response_text,
        },
    )
    append_outcome(folder.outcomes, row)
    if outcome is None and opts.task_monitor != "none":
        ui.say("  no outcome from the task monitor for this trial")
    return TrialResult(trial, row, outcome, count, events)


# --- the session ---------------------------------------------------------------------------------


def _prepare_folder(opts: SessionOptions, schedule: Schedule) -> tuple[ParticipantDir, set[int], set[str]]:
    folder = participant_dir(opts.study_dir, opts.participant)
    done_trials: set[int] = set()
    done_labels: set[str] = set()
    if folder.schedule.exists():
        if not opts.resume:
            raise FileExistsError(
                f"{folder.root} already has a session; use --resume to continue it "
                "or choose another participant id"
            )
        old = load_schedule(folder.schedule)

        def plan(s: Schedule) -> tuple:  # what must match; durations may differ (--trial-seconds)
            return s.seed, s.order, s.blind, [(t.interface, t.phase) for t in s.trials]

        if plan(old) != plan(schedule):
            raise ValueError(
                f"{folder.schedule} was made with a different seed or protocol; "
                "resume with the same --seed/--maps/trial counts"
            )
        if folder.outcomes.exists():
            done_trials = {int(r["trial"]) for r in read_outcomes(folder.outcomes)}
        if folder.questionnaire.exists():
            done_labels = {r.label for r in read_responses(folder.questionnaire)}
    else:
        folder.root.mkdir(parents=True, exist_ok=True)
        save_schedule(schedule, folder.schedule)
    return folder, done_trials, done_labels


def run_session(
    opts: SessionOptions,
    ui: TerminalUI | None = None,
    input_fn: Callable[[str], str] = input,
    stdin: TextIO | None = None,
) -> SessionResult:
    """The participant's whole session; returns what was recorded."""
    keep_discovery_local()
    ui = ui or TerminalUI()
    schedule = make_schedule(opts.participant, opts.protocol)
    if opts.trial_seconds is not None:
        schedule = with_trial_seconds(schedule, opts.trial_seconds)
    folder, done_trials, done_labels = _prepare_folder(opts, schedule)
    if opts.quiet_graph:
        quiet_loggers()
    interactive = opts.scripted is None
    stdin = stdin if stdin is not None else (sys.stdin if interactive else None)
    results: list[TrialResult] = []
    responses = []
    ui.say(
        f"Participant {opts.participant}: {len(schedule.blocks())} interfaces, "
        f"{len(schedule.trials)} trials. Task: pick the cup on the blue box, pour it into the red "
        "container, drop the cup in the green box."
    )
    if interactive:
        ui.say("During a trial: r + Enter = reset to the home pose, e + Enter = end the trial.")
    for block in schedule.blocks():
        first = block[0]
        if all(t.number in done_trials for t in block) and first.label in done_labels:
            continue
        ui.say(f"\n=== {first.display_name}: {len(block)} trials ===")
        for trial in block:
            if trial.number in done_trials:
                continue
            if opts.wait_for_enter:
                input_fn(
                    f"Press Enter to start trial {trial.index_in_block}/{len(block)} ({trial.phase}, "
                    f"{_clock(trial.duration_s)}) "
                )
            results.append(run_trial(opts, folder, schedule, trial, ui, stdin))
        if first.label not in done_labels:
            if opts.scripted is not None:
                answers = opts.scripted.answers(first.label)
            else:
                answers = ask(first.display_name, input_fn, ui.say)
            response = make_response(schedule.participant, first.block, first.label, first.interface, answers)
            append_response(folder.questionnaire, response)
            responses.append(response)
            ui.say(f"questionnaire for {first.display_name} saved")
    ui.say("\nSession complete. Thank you!")
    return SessionResult(folder, schedule, results, responses)
