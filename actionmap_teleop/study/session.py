"""Running a participant's session: one live graph per trial, a terminal UI, the questionnaires.

Each trial gets a fresh graph in its own rclpy context, from actionmap_teleop.graph like
`teleop`'s: the sim robot (so every trial starts at the home pose with the scene as
configured), the trial's interface (mode_switch, or joy_input + mapper with the map's
model), the gripper button, the joystick source, the task monitor (when this process runs
it; its trials are numbered with the study's) and the `StudyNode` recorder.

A trial starts only on Enter at an empty line, once its graph is up (joint states), the task
monitor answers and the joystick source is live (a first Joy received); until then the runner
says what is missing and waits (`q` + Enter stops the session). Its clock (and the monitor's
trial) starts when the stick first leaves the dead zone. It ends when its time is up ("time's
up"), when the experimenter types `e` (in the first EARLY_END_S s it asks again), or when the
task monitor publishes an outcome on its own (the cup is in the bin); otherwise the monitor's
end-trial service is called and its outcome awaited. A trial the experimenter ended can be
redone; if not, it is kept with ended_by = experimenter (analyze reports it apart). The
experimenter sees each outcome, and the sim's refused collisions and joint-limit holds. Keys
are read only during a trial; what was typed before a prompt or a trial is discarded. A run
without input (the stick never left the dead zone, or no Joy for silence_limit_s) is an
outcomes.csv row marked no_input, never a result: the trial is offered again.
The participant view (study/view.py, `opts.view`), a process of its own, is open for the
whole session; each trial tells it the blind label and the time left (StudyNode.show).

Recording: the trial's bag is written as it runs (nodes/study.py, crash-safe); a trial that
is interrupted (Ctrl-C, a crash) keeps its partial bag as `bag.interrupted<k>` with an
`interrupted<k>.json` note, and `--resume` runs it again. An interrupted session loses at
most the current trial's result (`--resume` continues after the last completed trial and
questionnaire, and says where). The graph's ROS logs go to the participant's `ros.log`,
not to the participant's terminal (the countdown line stays clean).

Ctrl-D at any prompt stops the session cleanly (`SessionStoppedError`); Ctrl-C interrupts it
(KeyboardInterrupt; `install_interrupt_flag` remembers it, for a Ctrl-C that surfaced as an
rclpy error); both can be resumed. A bag left by a killed run gets its metadata.yaml rebuilt
when it is set aside (ros.bag.reindex).

Single-blind: everything this module prints names the blind label only, trial folders are
named by it (layout.py), the bag's run info names it (render's overlay), and the graph's
nodes log at WARN so start-up lines ("loaded SCN map ...") do not reveal the map.
"""

from __future__ import annotations

import contextlib
import os
import select
import signal
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from actionmap_teleop.cartesian.modes import MODES, Mode
from actionmap_teleop.graph import (
    MODE_SWITCHING,
    PANDA,
    Interface,
    JoySource,
    LiveGraph,
    NodeSpec,
    keep_discovery_local,
    live_loop,
    quiet_loggers,
    with_overrides,
)
from actionmap_teleop.resources import config_file
from actionmap_teleop.ros.bag import reindex
from actionmap_teleop.ros.messages import parse_json_message
from actionmap_teleop.ros.params import load_yaml_parameters
from actionmap_teleop.study.layout import (
    NO_INPUT,
    SUBTASKS,
    ParticipantDir,
    append_outcome,
    outcome_row,
    participant_dir,
    read_outcomes,
    write_trial_record,
)
from actionmap_teleop.study.protocol import (
    BASELINE_LABEL,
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
from actionmap_teleop.study.view import ViewOptions, participant_view

JOY_SOURCES = ("joystick", "bag", "script", "sim_user")
EARLY_END_S = 5.0  # `e` sooner than this into a trial asks again (a slip of the finger)
READY_TIMEOUT_S = 30.0  # scripted sessions (nobody to wait for): give up on a graph not ready by then
NO_INPUT_RETRIES = 2  # scripted sessions: a trial without joystick input is run again at most this often
TASK_TEXT = ("pick the cup on the blue box, pour its contents into the red container, "
             "drop the cup in the green bin")
# The study's joystick, the Logitech Extreme 3D Pro as joy_linux numbers it (config/mode_switch.yaml).
BUTTON_NAMES = {0: "the trigger", 1: "the thumb button",
                **{b: f"the top button labelled {b + 1}" for b in range(2, 6)},
                **{b: f"the base button labelled {b + 1}" for b in range(6, 12)}}
HOLD_NAMES = {"COLLISION_REFUSED": "collision refused", "JOINT_LIMIT": "at a joint limit"}
_SIGINT = {"seen": False}


def install_interrupt_flag() -> None:
    """Ctrl-C raises KeyboardInterrupt as ever, and is remembered: a signal that lands inside an
    rclpy call surfaces as another error (pybind11's RuntimeError 'Unable to convert call
    argument'), which `interrupted()` then lets the caller treat as the Ctrl-C it was."""

    def on_sigint(signum, frame) -> None:
        _SIGINT["seen"] = True
        raise KeyboardInterrupt

    signal.signal(signal.SIGINT, on_sigint)


def interrupted() -> bool:
    """A Ctrl-C reached this process (install_interrupt_flag)."""
    return _SIGINT["seen"]


class SessionStoppedError(Exception):
    """The experimenter stopped the session at a prompt (Ctrl-D, or q while waiting)."""


class TrialNotReadyError(RuntimeError):
    """A scripted session's trial graph did not get ready (say what is missing)."""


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


def gripper_button() -> int:
    """The joystick button that toggles the gripper (config/gripper_button.yaml)."""
    return int(load_yaml_parameters(config_file("gripper_button.yaml"), "gripper_button")["button"])


def button_text(b: int) -> str:
    """A joystick button as the experimenter finds it: "button 1 (the thumb button)"."""
    return f"button {b} ({BUTTON_NAMES[b]})" if b in BUTTON_NAMES else f"button {b}"


def mode_hint() -> str:
    """Which buttons switch modes (config/mode_switch.yaml), said before a mode-switching block."""
    p = load_yaml_parameters(config_file("mode_switch.yaml"), "mode_switch")
    names = ", ".join(m.title for m in MODES)
    return (f"To switch modes: joystick {button_text(int(p['next_mode_button']))} goes to the next mode, "
            f"{button_text(int(p['previous_mode_button']))} to the previous one ({names}; the status line "
            "shows the current one, and so does the participant's view).")


def grasp_hint() -> str:
    return f"To grasp: joystick {button_text(gripper_button())} closes the gripper; press it again to open."


@dataclass
class SessionOptions:
    study_dir: Path
    participant: int
    protocol: ProtocolConfig
    trial_seconds: float | None = None  # every trial this long (dry runs, tests)
    joy: str = "joystick"  # joystick | bag | script | sim_user (a simulated participant)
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
    ros_log: bool = True  # the graph's ROS logs (stderr) to the participant's ros.log
    ready_timeout: float = READY_TIMEOUT_S  # scripted sessions only
    view: ViewOptions | None = None  # the participant view (study/view.py); None: none
    robot: str = PANDA  # the arm of every trial (graph.live_loop's robot): a profile's name or file
    namespace: str = "/"  # of every trial's nodes and the view's (graph.LiveGraph's namespace)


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


def _mode_title(label: str) -> str:
    """A mode topic's label as the screens name it (an unknown one as it came)."""
    try:
        return Mode.from_label(label).title
    except ValueError:
        return label


def _clock(seconds: float) -> str:
    s = max(0, int(seconds + 0.999))
    return f"{s // 60:02d}:{s % 60:02d}"


def describe_event(event: dict[str, Any]) -> str:
    for key in ("event", "type", "name"):
        if isinstance(event.get(key), str):
            return event[key]
    return ", ".join(f"{k}={v}" for k, v in list(event.items())[:2])


def format_status(
    trial: Trial, block_size: int, remaining_s: float, resets: int, last_event: str = "",
    mode: str | None = None, hold: str = "",
) -> str:
    """The countdown line: only the blind label, never the true interface."""
    parts = [
        trial.display_name,
        f"trial {trial.index_in_block}/{block_size} ({trial.phase})",
        f"{_clock(remaining_s)} left",
    ]
    if mode:
        parts.append(f"mode: {_mode_title(mode)}")
    parts.append(f"resets {resets}")
    if last_event:
        parts.append(f"last: {last_event}")
    if hold:
        parts.append(f"robot: {HOLD_NAMES.get(hold, hold)}")
    return " | ".join(parts)


def describe_outcome(outcome: dict[str, Any] | None, row: dict[str, str]) -> str:
    """One line for the experimenter: the outcome and which sub-tasks were done."""
    if outcome is None:
        return "outcome: none (no outcome from the task monitor)"
    names = {"picked": "picked", "poured": "poured", "in_bin": "in bin"}
    done = ", ".join(f"{names[k]} {'yes' if row.get(k) == '1' else 'no'}" for k in SUBTASKS)
    return f"outcome: {row['outcome']} ({done}), resets {row.get('resets') or '?'}"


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


EOF_KEY = "<eof>"  # Keys.line() on Ctrl-D (a terminal) or a closed input


class Keys:
    """Lines typed at the terminal, read without blocking, only while they mean something.

    Reads the file descriptor itself (not Python's buffer), so nothing typed is held back;
    `discard` drops whatever was typed so far (tcflush on a terminal, else it drains what
    select() says is waiting), called before every prompt and every trial. A stream without
    a file descriptor (a StringIO) gives no keys.
    """

    def __init__(self, stream: TextIO | None) -> None:
        self.fd: int | None = None
        self.tty = False
        self.closed = False
        self._buffer = b""
        if stream is not None:
            try:
                self.fd = stream.fileno()
                self.tty = os.isatty(self.fd)
            except (AttributeError, OSError, ValueError):
                self.fd = None

    def _ready(self) -> bool:
        if self.fd is None or self.closed:
            return False
        try:
            ready, _, _ = select.select([self.fd], [], [], 0)
        except (ValueError, OSError):
            self.fd = None
            return False
        return bool(ready)

    def discard(self) -> None:
        self._buffer = b""
        if self.fd is None or self.closed:
            return
        if self.tty:
            import termios

            with contextlib.suppress(termios.error, OSError):
                termios.tcflush(self.fd, termios.TCIFLUSH)
            return
        while self._ready():
            data = os.read(self.fd, 4096)
            if not data:
                self.closed = True
                return

    def line(self) -> str | None:
        """The next line typed (stripped, lower case), EOF_KEY on end of input, or None."""
        if b"\n" not in self._buffer and self._ready():
            data = os.read(self.fd, 4096)
            if not data:
                if not self.tty:  # a closed pipe stays closed; a terminal's Ctrl-D is one key
                    self.closed = True
                self._buffer = b""
                return EOF_KEY
            self._buffer += data
        if b"\n" in self._buffer:
            text, self._buffer = self._buffer.split(b"\n", 1)
            return text.decode(errors="replace").strip().lower()
        return None


def terminal_input(text: str) -> str:
    """input() for a terminal that a Ctrl-C always interrupts.

    input() checks for a signal only when its read() is interrupted: a SIGINT that lands
    between writing the prompt and entering read() is noted and then never acted on, and the
    study hung at the prompt (17 of 40 Ctrl-Cs sent as the prompt appeared, with one busy
    process beside it). Waiting in select() with a timeout returns to Python, which raises the
    noted KeyboardInterrupt. A terminal in canonical mode hands over one line per read();
    Ctrl-D on an empty line reads nothing: EOFError, as input() raises.
    """
    sys.stdout.write(text)
    sys.stdout.flush()
    fd = sys.stdin.fileno()
    while not select.select([fd], [], [], 0.1)[0]:
        pass
    data = os.read(fd, 4096)
    if not data:
        raise EOFError
    return data.decode(errors="replace").rstrip("\r\n")


def prompter(input_fn: Callable[[str], str], keys: Keys) -> Callable[[str], str]:
    """input_fn that first drops what was typed before the prompt; Ctrl-D: SessionStoppedError."""

    def prompt(text: str) -> str:
        keys.discard()
        try:
            return input_fn(text)
        except EOFError:
            raise SessionStoppedError("end of input (Ctrl-D) at a prompt") from None

    return prompt


@contextlib.contextmanager
def ros_logs_to(path: Path | None) -> Iterator[None]:
    """Send this process's stderr (where the ROS nodes log) to `path` while the block runs."""
    if path is None:
        yield
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    sys.stderr.flush()
    saved = os.dup(2)
    with path.open("ab") as log:
        os.dup2(log.fileno(), 2)
        try:
            yield
        finally:
            with contextlib.suppress(Exception):
                sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)


# --- the trial graph -----------------------------------------------------------------------------


def joy_source(opts: SessionOptions, trial: Trial) -> JoySource:
    if opts.joy not in JOY_SOURCES:
        raise ValueError(f"unknown joystick source {opts.joy!r} ({', '.join(JOY_SOURCES)})")
    if opts.joy == "sim_user":  # a simulated participant, closed loop, for dry runs
        from actionmap_teleop.study.simulated import TrialSpec, user_overrides

        spec = TrialSpec(trial.interface, seed=100 * (opts.participant - 1) + trial.number - 1,
                         time_limit=trial.duration_s + 30.0, model=opts.models.get(trial.interface),
                         allow_list=opts.allow_list)
        return JoySource("sim_user", overrides=user_overrides(spec))
    # A recording starts once the interface and the recorder listen, and goes round again.
    replay = opts.joy != "joystick"
    return JoySource(opts.joy, opts.joy_file, opts.joy_dev, loop=replay,
                     wait_for_subscribers=2 if replay else 0)


def trial_graph(opts: SessionOptions, trial: Trial) -> list[NodeSpec]:
    """The trial's nodes: the live loop with the gripper button, the study's recorder and
    (internal) the task monitor, which numbers its trial with the study's number."""
    interface = Interface(trial.interface, opts.models.get(trial.interface), opts.allow_list)
    specs = live_loop(interface, joy_source(opts, trial), gripper=True,
                      task_monitor=opts.task_monitor == "internal", recorder=opts.study_overrides,
                      robot=opts.robot)
    return with_overrides(specs, {"task_monitor": {"first_trial": trial.number}})


def _spare(path: Path, kind: str) -> Path:
    k = 1
    while path.with_name(f"{path.name}.{kind}{k}").exists():
        k += 1
    return path.with_name(f"{path.name}.{kind}{k}")


def set_aside(bag: Path, kind: str, note: dict[str, Any]) -> Path | None:
    """Move a trial's bag out of the way as bag.<kind><k> with a <kind><k>.json note beside it."""
    if not bag.exists():
        return None
    spare = _spare(bag, kind)
    bag.rename(spare)
    with contextlib.suppress(ValueError):  # a killed writer's bag gets its metadata.yaml: it opens anywhere
        reindex(spare)
    suffix = spare.name.split(".", 1)[1]
    write_trial_record(bag.parent / f"{suffix}.json", {"bag": spare.name, **note})
    return spare


def _missing(opts: SessionOptions, study, monitor_needed: bool) -> list[str]:
    missing = []
    name = study.resolve_topic_name  # as the experimenter sees them: /joy, or /left/joy in a namespace
    if not study.log.joint_states_received:
        missing.append(f"the robot simulation ({name(study.params['joint_state_topic'])})")
    if monitor_needed and not study.monitor_available():
        missing.append(f"the task monitor ({study.params['end_trial_service']})")
    if not study.log.joy_received and opts.joy != "sim_user":  # the simulated user starts with the trial
        joy = name(study.params["joy_topic"])
        if opts.joy == "joystick":
            dev = opts.joy_dev or "the joystick device"
            missing.append(f"joystick input on {joy} (nothing from {dev}: "
                           "is the joystick plugged in and switched on?)")
        else:
            missing.append(f"joystick input on {joy} (the {opts.joy} source)")
    return missing


def wait_until_ready(opts: SessionOptions, graph, ui: TerminalUI, keys: Keys | None) -> None:
    """Spin until the graph is up, the monitor answers and a first Joy came; say what is missing.

    Interactive: waits as long as it takes (q + Enter or Ctrl-D: SessionStoppedError). Scripted:
    TrialNotReadyError after opts.ready_timeout s.
    """
    study = graph["study"]
    internal = opts.task_monitor == "internal"
    began = time.monotonic()
    deadline = began + (opts.ready_timeout if keys is None else float("inf"))
    external_deadline = began + study.params["service_timeout"]
    warned_external = False
    shown: list[str] = []
    shown_at = 0.0
    if keys is not None:
        keys.discard()
    while True:
        graph.spin_once(0.02)
        now = time.monotonic()
        missing = _missing(opts, study, internal)
        if opts.task_monitor == "external" and not study.monitor_available():
            if now < external_deadline:
                missing.append(f"the task monitor ({study.params['end_trial_service']})")
            elif not warned_external:
                ui.say(f"  (no task monitor at {study.params['end_trial_service']}: "
                       "the trial is recorded without an outcome)")
                warned_external = True
        if not missing:
            if shown:
                ui.say("  ready.")
            return
        if now > deadline:
            raise TrialNotReadyError("the trial cannot start; missing: " + "; ".join(missing))
        if now - began > 1.0 and (missing != shown or now - shown_at > 15.0):
            hint = " (q + Enter stops the session)" if keys is not None else ""
            ui.say("  waiting for: " + "; ".join(missing) + hint)
            shown, shown_at = missing, now
        if keys is not None:
            key = keys.line()
            if key in ("q", EOF_KEY):
                raise SessionStoppedError("stopped while waiting for the trial's graph")
            if key:
                ui.say("  the trial starts once the graph is ready; q + Enter stops the session")


def wait_for_stick(graph) -> str:
    """Spin until the stick leaves the dead zone (the clock starts then): '' or why it did not.

    Keys typed meanwhile wait for the trial's loop: an `e` or `r` then acts on the trial.
    """
    study = graph["study"]
    since = time.monotonic()
    limit = study.params["start_wait_s"]
    while study.log.last_deflection_at <= since:
        graph.spin_once(0.02)
        if time.monotonic() - since > limit:
            return f"the stick did not leave the dead zone within {limit:g} s of 'go'"
    return ""


def record_no_input(folder: ParticipantDir, schedule: Schedule, trial: Trial, ui: TerminalUI, why: str,
                    elapsed: float) -> None:
    """A run without input: its bag set aside, an outcomes.csv row marked no_input (not scored)."""
    spare = set_aside(folder.bag(trial), "noinput", {"why": why, "elapsed_s": round(elapsed, 3)})
    row = outcome_row(schedule.participant, trial, None, elapsed_s=elapsed, ended_by=NO_INPUT, study_resets=0,
                      bag=str(spare.relative_to(folder.root)) if spare is not None else "")
    row["outcome"], row["missing_keys"] = NO_INPUT, ""
    append_outcome(folder.outcomes, row)
    ui.say(f"  no input: {why}. This run is not scored; the trial is offered again.")


def wait_for_start(prompt: Callable[[str], str], ui: TerminalUI, text: str) -> None:
    """Only Enter on an empty line starts a trial; q + Enter stops the session; anything else asks again."""
    while True:
        answer = prompt(text).strip().lower()
        if not answer:
            return
        if answer == "q":
            raise SessionStoppedError("q at a prompt")
        ui.say(f"  {answer!r} does not start the trial: Enter alone starts it, q + Enter stops the session")


def _ask_redo(prompt: Callable[[str], str], elapsed: float) -> bool:
    while True:
        answer = prompt(f"  The trial ended after {elapsed:.1f} s. Redo it? [y/n] ").strip().lower()
        if answer in ("y", "yes", ""):
            return True
        if answer in ("n", "no"):
            return False


@dataclass
class _TrialRun:
    """One run of a trial, as run_trial's steps fill it in: how it ended and what it recorded."""

    trial: Trial
    block_size: int
    bag: Path
    hold: tuple[str, ...]  # nodes started with the trial (the simulated participant), not with the graph
    started: bool = False  # recording: an interruption keeps the bag
    start: float = field(default_factory=time.monotonic)
    elapsed: float = 0.0
    ended_by: str = "time"  # time | experimenter | task | no_input
    no_input: str = ""  # why the run is not a result ('' when it is)
    outcome: dict[str, Any] | None = None
    response_text: str = ""  # the end-trial service's answer
    counts: dict[str, int] = field(default_factory=dict)  # topic -> messages recorded
    joy_messages: int = 0
    events: list[dict[str, Any]] = field(default_factory=list)
    resets: int = 0
    deflected: bool = False
    holds: dict[str, int] = field(default_factory=dict)
    loop: dict[str, int] | None = None  # the sim's cycles and late cycles during the trial
    bag_error: BaseException | None = None


def run_trial(
    opts: SessionOptions,
    folder: ParticipantDir,
    schedule: Schedule,
    trial: Trial,
    ui: TerminalUI,
    interactive_stdin: TextIO | None,
    prompt: Callable[[str], str] | None = None,
) -> TrialResult | None:
    """One trial; None when it is not a result (no input, or ended by the experimenter and redone)."""
    keys = Keys(interactive_stdin) if interactive_stdin is not None else None
    block_size = sum(1 for t in schedule.trials if t.block == trial.block)
    folder.trial_dir(trial).mkdir(parents=True, exist_ok=True)
    bag = folder.bag(trial)
    left = set_aside(bag, "interrupted", {"why": "left by a run of this trial that did not finish"})
    if left is not None:
        ui.say(f"  the recording of the run that did not finish is kept in {left.relative_to(folder.root)}")
    # A simulated participant is live by construction; its clock starts with the trial.
    run = _TrialRun(trial, block_size, bag, ("sim_user",) if opts.joy == "sim_user" else ())
    try:
        if not _run_graph(opts, folder, schedule, ui, keys, run):
            return None
    except BaseException as err:
        _keep_interrupted(run, folder, ui, err)
        raise
    return _score(opts, folder, schedule, ui, prompt, run)


def _run_graph(opts: SessionOptions, folder: ParticipantDir, schedule: Schedule, ui: TerminalUI,
               keys: Keys | None, run: _TrialRun) -> bool:
    """The trial's graph from 'ready' to its outcome; False: the stick never moved (recorded)."""
    trial = run.trial
    log = folder.root / "ros.log" if opts.ros_log else None
    specs = trial_graph(opts, trial)
    with ros_logs_to(log), LiveGraph(specs, domain_id=opts.domain_id, hold=run.hold,
                                     namespace=opts.namespace) as graph:
        study = graph["study"]
        graph.discover()
        wait_until_ready(opts, graph, ui, keys)
        if keys is not None:
            keys.discard()  # keys typed before the start mean nothing now
        study.show(trial.display_name, trial.duration_s, running=False)  # the participant view
        ui.say(f"{trial.display_name}, trial {trial.index_in_block}/{run.block_size} ({trial.phase}): go!"
               + ("" if run.hold else " (the clock starts when the stick moves)"))
        run.no_input = "" if run.hold else wait_for_stick(graph)
        if run.no_input:
            record_no_input(folder, schedule, trial, ui, run.no_input, 0.0)
            return False
        _start_recording(opts, graph, schedule, ui, run)
        scripted_resets = opts.scripted.resets_for(trial.number) if opts.scripted else []
        _countdown(graph, keys, scripted_resets, ui, run)
        _say_end(study, ui, run)
        _collect(opts, graph, run)
    return True


def _start_recording(opts: SessionOptions, graph, schedule: Schedule, ui: TerminalUI, run: _TrialRun) -> None:
    """The bag, the monitor's trial and (held) the simulated participant start: the clock runs."""
    study, trial = graph["study"], run.trial
    # The bag names the blind label only (render's overlay shows it); the key is the schedule's.
    shown = trial.interface if trial.label == BASELINE_LABEL else trial.display_name
    study.start(run.bag, info={"interface": shown, "label": trial.label, "source": "study",
                               "participant": schedule.participant, "trial": trial.number})
    run.started = True
    if opts.task_monitor != "none" and not study.request_start():
        ui.say(f"  (the task monitor offers no {study.params['reset_trial_service']}: "
               "it scores from its own start)")
    if run.hold:
        graph.spin_for(0.1)  # the set-up reset first
        graph.start("sim_user")
    run.start = time.monotonic()


def _countdown(graph, keys: Keys | None, scripted_resets: list[float], ui: TerminalUI,
               run: _TrialRun) -> None:
    """Spin until the time is up, the experimenter ends it, the monitor scores it or the stick goes
    silent (run.ended_by says which); the status line and the participant view follow the clock."""
    study, trial, start = graph["study"], run.trial, run.start
    study.show(trial.display_name, trial.duration_s, running=True)
    shown_at = start  # the view counts down itself; a message a second keeps it in step
    confirm_end = False
    silence = study.params["silence_limit_s"]
    while run.elapsed < trial.duration_s:
        graph.spin_once(0.02)
        run.elapsed = elapsed = time.monotonic() - start
        if start + elapsed - shown_at >= 1.0:
            study.show(trial.display_name, trial.duration_s - elapsed, running=True)
            shown_at = start + elapsed
        quiet = time.monotonic() - max(study.log.last_joy_at, start)
        if quiet > silence:
            run.no_input, run.ended_by = f"no joystick messages for {quiet:.1f} s", NO_INPUT
            break
        while scripted_resets and elapsed >= scripted_resets[0]:
            scripted_resets.pop(0)
            study.request_reset()
        command = keys.line() if keys is not None else None
        if command == "e" and (confirm_end or elapsed >= EARLY_END_S):
            run.ended_by = "experimenter"
            break
        confirm_end = _on_key(command, study, ui, elapsed) or confirm_end
        if study.log.outcome is not None:  # the monitor ended the trial itself
            run.ended_by = "task"
            break
        last = describe_event(study.log.events[-1]) if study.log.events else ""
        ui.status(format_status(trial, run.block_size, trial.duration_s - elapsed, study.log.resets, last,
                                study.log.mode if trial.interface == MODE_SWITCHING else None,
                                study.log.hold[0] if study.log.hold else ""))


def _on_key(command: str | None, study, ui: TerminalUI, elapsed: float) -> bool:
    """A key typed during the trial (not the `e` that ends it); True: an early `e`, to be confirmed."""
    if command == "r":
        if study.request_reset():
            ui.say("  reset: back to the home pose")
    elif command == "e":
        ui.say(f"  only {elapsed:.1f} s into the trial: e + Enter again ends it "
               "(you can then redo it)")
        return True
    elif command == EOF_KEY:
        ui.say("  (Ctrl-D does nothing during a trial: e + Enter ends it, "
               "Ctrl-C stops the session)")
    elif command:
        ui.say(f"  unknown key {command!r}: r + Enter = reset to the home pose, "
               "e + Enter = end the trial")
    return False


def _say_end(study, ui: TerminalUI, run: _TrialRun) -> None:
    """The final status line and why the trial ended; the view shows the time it stopped at."""
    trial = run.trial
    if run.ended_by == "time":
        run.elapsed = min(time.monotonic() - run.start, trial.duration_s)
    elapsed = run.elapsed
    study.show(trial.display_name, trial.duration_s - elapsed, running=False)
    mode = study.log.mode if trial.interface == MODE_SWITCHING else None
    ui.status(format_status(trial, run.block_size, trial.duration_s - elapsed, study.log.resets, mode=mode),
              force=True)
    ui.end_status()
    ui.say({"time": "  time's up: the trial is over.",
            "experimenter": f"  trial ended by the experimenter after {elapsed:.1f} s.",
            NO_INPUT: f"  trial stopped after {elapsed:.1f} s: the joystick went silent.",
            "task": f"  trial ended after {elapsed:.1f} s: the cup is in the green bin."}[run.ended_by])


def _collect(opts: SessionOptions, graph, run: _TrialRun) -> None:
    """The monitor's outcome (asked for when it gave none), then the recording closed and tallied."""
    study = graph["study"]
    if study.log.outcome is None and opts.task_monitor != "none" and not run.no_input:
        future = study.request_end()
        if future is not None:
            graph.spin_until(lambda: study.log.outcome is not None, study.params["outcome_timeout"])
            if future.done() and future.result() is not None:
                run.response_text = future.result().message
    graph.spin_for(0.1)  # the last messages into the bag
    run.outcome = study.log.outcome
    if run.outcome is None and run.response_text:  # a monitor may answer with the outcome itself
        doc = parse_json_message(run.response_text)
        run.outcome = doc if doc is not None and "outcome" in doc else None
    study.stop()
    run.counts, run.events, run.resets = dict(study.log.recorded), list(study.log.events), study.log.resets
    run.joy_messages = run.counts.get(study.params["joy_topic"], 0)
    run.deflected = study.log.deflected or not run.hold  # not held: the stick moved to start the clock
    run.holds = dict(study.log.holds)
    run.loop = study.log.loop_timing()
    run.bag_error = study.log.stream.error if study.log.stream is not None else None


def _keep_interrupted(run: _TrialRun, folder: ParticipantDir, ui: TerminalUI, err: BaseException) -> None:
    """An interrupted trial's partial bag, set aside with why (the graph, and its writer, are gone)."""
    if not run.started:
        return
    why = ("KeyboardInterrupt (Ctrl-C)" if interrupted()
           else type(err).__name__ + (f": {err}" if str(err) else ""))
    spare = set_aside(run.bag, "interrupted", {
        "why": why,
        "elapsed_s": round(time.monotonic() - run.start, 3)})
    if spare is not None:
        ui.say(f"\n  trial interrupted: its recording so far is kept in "
               f"{spare.relative_to(folder.root)}")


LATE_BUDGET = 0.01  # of the sim's control cycles: more, and the trial ran on a machine too busy for it


def describe_loop(loop: dict[str, int], view: bool, simulated_user: bool = False) -> str:
    """One line on the sim's control loop during the trial; a warning over LATE_BUDGET, with
    what to try (the view's options only while it is open). A simulated participant is named
    as a cause: its decisions (a few ms each, 25 a second) run in the control loop's process."""
    share = loop["late_cycles"] / loop["cycles"]
    text = f"control loop: {loop['late_cycles']} of {loop['cycles']} cycles late ({100 * share:.1f} %)"
    if share > LATE_BUDGET:
        remedy = "close other programs" + (", --no-view or a smaller --view-size" if view else "")
        if simulated_user:
            remedy += ("; the simulated participant decides in the control loop's process, so it "
                       "makes some cycles late itself: for timing, study_sim --lockstep")
        text += (f", over the {100 * LATE_BUDGET:g} % budget: the machine was too busy for this trial "
                 f"({remedy}; README, User study)")
    return text


def _score(opts: SessionOptions, folder: ParticipantDir, schedule: Schedule, ui: TerminalUI,
           prompt: Callable[[str], str] | None, run: _TrialRun) -> TrialResult | None:
    """The finished run: not a result (no input; ended early and redone), or its row and record."""
    trial, elapsed = run.trial, run.elapsed
    if run.bag_error is not None:
        ui.say(f"  warning: the bag could not be written completely: {run.bag_error}")
    if run.holds:
        ui.say("  robot: " + ", ".join(f"{HOLD_NAMES.get(k, k)} {n}x" for k, n in run.holds.items()))
    if run.loop is not None and run.loop["cycles"] > 0:
        simulated = opts.joy == "sim_user"
        ui.say("  " + describe_loop(run.loop, view=opts.view is not None, simulated_user=simulated))
    if not run.no_input and (run.joy_messages == 0 or not run.deflected):
        run.no_input = ("no joystick input during the trial" if run.joy_messages == 0
                        else "the stick never left the dead zone")
    if run.no_input:
        record_no_input(folder, schedule, trial, ui, run.no_input, elapsed)
        return None
    if run.ended_by == "experimenter" and prompt is not None and _ask_redo(prompt, elapsed):
        set_aside(run.bag, "redone", {"why": "ended early, redone", "elapsed_s": elapsed})
        ui.say("  the trial will be run again.")
        return None
    return _keep_result(opts, folder, schedule, ui, run)


def _keep_result(opts: SessionOptions, folder: ParticipantDir, schedule: Schedule, ui: TerminalUI,
                 run: _TrialRun) -> TrialResult:
    """The trial's outcomes.csv row and trial.json; the outcome said to the experimenter."""
    trial, count = run.trial, sum(run.counts.values())
    row = outcome_row(
        schedule.participant,
        trial,
        run.outcome,
        elapsed_s=run.elapsed,
        ended_by=run.ended_by,
        study_resets=run.resets,
        bag=str(run.bag.relative_to(folder.root)) if count else "",
    )
    write_trial_record(
        folder.trial_dir(trial) / "trial.json",
        {
            "trial": trial.__dict__,
            "robot": opts.robot,
            "elapsed_s": run.elapsed,
            "ended_by": run.ended_by,
            "outcome": run.outcome,
            "study_resets": run.resets,
            "messages": count,
            "topics": run.counts,
            "events": run.events,
            "robot_holds": run.holds,
            "control_loop": run.loop,
            "end_trial_response": run.response_text,
        },
    )
    append_outcome(folder.outcomes, row)
    ui.say("  " + describe_outcome(run.outcome, row))
    return TrialResult(trial, row, run.outcome, count, run.events)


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

        differs = _plan_differs(old, schedule)
        if differs:
            raise ValueError(
                f"{folder.schedule} was made with another {differs}; resume with the options the "
                "session began with (--seed, --maps, --training-trials, --testing-trials)"
            )
        if folder.outcomes.exists():
            rows = read_outcomes(folder.outcomes)
            done_trials = {int(r["trial"]) for r in rows if r["outcome"] != NO_INPUT}
        if folder.questionnaire.exists():
            done_labels = {r.label for r in read_responses(folder.questionnaire)}
    else:
        folder.root.mkdir(parents=True, exist_ok=True)
        save_schedule(schedule, folder.schedule)
    return folder, done_trials, done_labels


def _plan_differs(old: Schedule, new: Schedule) -> str:
    """What of the plan differs between the saved schedule and this one ('' when nothing does).
    Durations may differ: they come from the saved schedule unless --trial-seconds says (_durations)."""
    if old.seed != new.seed:
        return f"seed ({old.seed}, now {new.seed})"
    if (old.order, old.blind) != (new.order, new.blind):
        return "set or order of interfaces (--maps)"
    if [(t.interface, t.phase) for t in old.trials] != [(t.interface, t.phase) for t in new.trials]:
        return "number of trials per phase"
    return ""


def _durations(opts: SessionOptions, folder: ParticipantDir, schedule: Schedule, ui: TerminalUI) -> Schedule:
    """On resume, the trials last what they lasted when the session began, unless --trial-seconds
    sets them again (then said in one line): a participant never gets a silent mix."""
    old = load_schedule(folder.schedule)
    before = sorted({t.duration_s for t in old.trials})
    if opts.trial_seconds is None:
        return Schedule(schedule.participant, schedule.seed, schedule.order, schedule.blind, old.trials,
                        schedule.config)
    if before != [float(opts.trial_seconds)]:
        ui.say(f"resume: trials now last {opts.trial_seconds:g} s (--trial-seconds); the session began "
               f"with {', '.join(f'{d:g}' for d in before)} s")
    return schedule


def where_it_picks_up(schedule: Schedule, done_trials: set[int], done_labels: set[str]) -> str:
    """What a resumed session does next, in the participant's words (blind labels only)."""
    for block in schedule.blocks():
        first = block[0]
        for trial in block:
            if trial.number not in done_trials:
                return (f"trial {trial.number} of {len(schedule.trials)}: {trial.display_name}, "
                        f"trial {trial.index_in_block}/{len(block)} ({trial.phase})")
        if first.label not in done_labels:
            return f"the questionnaire for {first.display_name}"
    return "nothing: the session is complete"


def run_session(
    opts: SessionOptions,
    ui: TerminalUI | None = None,
    input_fn: Callable[[str], str] | None = None,
    stdin: TextIO | None = None,
) -> SessionResult:
    """The participant's whole session; returns what was recorded.

    Raises SessionStoppedError (Ctrl-D at a prompt, q while waiting), KeyboardInterrupt (Ctrl-C),
    TrialNotReadyError (a scripted session whose graph never got ready).
    """
    with contextlib.ExitStack() as stack:
        if opts.quiet_graph:
            stack.enter_context(quiet_loggers())
        return _session(opts, ui, input_fn, stdin, stack)


def _session(opts: SessionOptions, ui: TerminalUI | None, input_fn: Callable[[str], str] | None,
             stdin: TextIO | None, stack: contextlib.ExitStack) -> SessionResult:
    keep_discovery_local()
    os.environ.setdefault("RCUTILS_COLORIZED_OUTPUT", "0")  # plain text in ros.log
    ui = ui or TerminalUI()
    schedule = make_schedule(opts.participant, opts.protocol)
    if opts.trial_seconds is not None:
        schedule = with_trial_seconds(schedule, opts.trial_seconds)
    resumed = opts.resume and participant_dir(opts.study_dir, opts.participant).schedule.exists()
    folder, done_trials, done_labels = _prepare_folder(opts, schedule)
    if resumed:
        schedule = _durations(opts, folder, schedule, ui)
    stack.enter_context(participant_view(opts.view, folder.root / "view.log", opts.domain_id, ui.say,
                                         opts.namespace))
    interactive = opts.scripted is None
    stdin = stdin if stdin is not None else (sys.stdin if interactive else None)
    keys = Keys(stdin)
    # On this process's terminal (Keys checked it): terminal_input; a pipe may hold several lines.
    prompt = prompter(input_fn or (terminal_input if keys.tty and stdin is sys.stdin else input), keys)
    result = SessionResult(folder, schedule, [], [])
    _greet(opts, schedule, ui, interactive)
    if resumed:
        _say_resumed(folder, schedule, done_trials, done_labels, ui)
    for block in schedule.blocks():
        first = block[0]
        if all(t.number in done_trials for t in block) and first.label in done_labels:
            continue
        ui.say(f"\n=== {first.display_name}: {len(block)} trials ===")
        if first.interface == MODE_SWITCHING:
            ui.say(mode_hint())
        if folder.clip(first.label).exists():
            ui.say(f"Before the first trial, show the clip of what the stick does with {first.display_name}: "
                   f"{folder.clip(first.label)}")
        for trial in block:
            if trial.number not in done_trials:
                result.trials.append(_run_until_result(opts, result, trial, ui, prompt, stdin, len(block)))
        if first.label not in done_labels:
            result.responses.append(_questionnaire(opts, result, first, ui, prompt))
    ui.say("\nSession complete. Thank you!")
    return result


def _greet(opts: SessionOptions, schedule: Schedule, ui: TerminalUI, interactive: bool) -> None:
    ui.say(
        f"Participant {opts.participant}: {len(schedule.blocks())} interfaces, "
        f"{len(schedule.trials)} trials. Task: {TASK_TEXT}."
    )
    ui.say(grasp_hint())
    if interactive:
        ui.say("During a trial: r + Enter = reset to the home pose, e + Enter = end the trial "
               "(you may then redo it). The clock starts when the stick moves.")


def _say_resumed(folder: ParticipantDir, schedule: Schedule, done_trials: set[int], done_labels: set[str],
                 ui: TerminalUI) -> None:
    """Where a resumed session picks up, and the recordings that interrupted runs left."""
    done_dirs = {folder.trial_dir(t) for t in schedule.trials if t.number in done_trials}
    interrupted = sorted(str(p.relative_to(folder.root)) for p in folder.root.glob("trials/*/bag*")
                         if p.is_dir() and (".interrupted" in p.name
                                            or (p.name == "bag" and p.parent not in done_dirs)))
    next_up = where_it_picks_up(schedule, done_trials, done_labels)
    ui.say(f"Resuming: {len(done_trials)} of {len(schedule.trials)} trials and {len(done_labels)} "
           f"questionnaire(s) done; picking up at {next_up}.")
    if interrupted:
        ui.say("  recordings of interrupted trials (kept): " + ", ".join(interrupted))


def _run_until_result(opts: SessionOptions, session: SessionResult, trial: Trial, ui: TerminalUI,
                      prompt: Callable[[str], str], stdin: TextIO | None, block_size: int) -> TrialResult:
    """The trial, run again until it gives a result (a scripted session gives up after NO_INPUT_RETRIES)."""
    interactive = opts.scripted is None
    retries = 0
    while True:
        if opts.wait_for_enter:
            wait_for_start(prompt, ui, f"Press Enter to start trial {trial.index_in_block}/"
                           f"{block_size} ({trial.phase}, {_clock(trial.duration_s)}) ")
        result = run_trial(opts, session.folder, session.schedule, trial, ui, stdin if interactive else None,
                           prompt if interactive else None)
        if result is not None:
            return result
        retries += 1
        if not interactive and retries > NO_INPUT_RETRIES:
            raise TrialNotReadyError(f"trial {trial.number} got no joystick input in {retries} tries")


def _questionnaire(opts: SessionOptions, session: SessionResult, first: Trial, ui: TerminalUI,
                   prompt: Callable[[str], str]):
    """The block's questionnaire (asked, or the scripted answers), saved at once."""
    if opts.scripted is not None:
        answers = opts.scripted.answers(first.label)
    else:
        answers = ask(first.display_name, prompt, ui.say)
    response = make_response(session.schedule.participant, first.block, first.label, first.interface, answers)
    append_response(session.folder.questionnaire, response)
    ui.say(f"questionnaire for {first.display_name} saved")
    return response
