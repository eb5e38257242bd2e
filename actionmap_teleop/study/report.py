"""`analyze`: tables, tests and plots over a study folder (layout.py).

The design is within subjects: every participant uses every interface. Units of analysis:
- questionnaires: one answer per participant and interface;
- success: the task monitor's outcome per trial, testing trials by default, summarised
  as one rate per participant and interface (the participant's trials are not
  independent of each other). Tables and plots show the mean of these rates with a
  95 % t-interval over participants; pooled-trial counts with Wilson intervals are kept
  in a table labelled as pooled.
Default tests: Friedman on the complete cases (participants with every interface), then
pairwise Wilcoxon signed-rank tests (Holm) only after a significant Friedman test.
The paper's Kruskal–Wallis and Dunn tests (independent groups) follow, labelled as such,
Dunn again only after a significant omnibus test. Too few participants for the tests to
find anything (stats.min_friedman_p, min_wilcoxon_p) is a warning.
Interfaces are resolved through each participant's schedule.json (the blind labels'
ground truth), not through the names written in the CSVs; disagreements are reported.
"""

from __future__ import annotations

import contextlib
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from actionmap_teleop.study import plots
from actionmap_teleop.study.layout import MISSING, NO_INPUT, SUBTASKS, participants, read_outcomes
from actionmap_teleop.study.protocol import TESTING, Schedule, Trial, load_schedule
from actionmap_teleop.study.questionnaire import (
    LIKERT_ITEMS,
    LIKERT_KEYS,
    TLX_KEYS,
    TLX_SCALES,
    read_responses,
)
from actionmap_teleop.study.stats import (
    ALPHA,
    MIN_PARTICIPANTS,
    DunnPair,
    FriedmanResult,
    KruskalResult,
    WilcoxonPair,
    dunn,
    friedman,
    kruskal,
    mean_ci,
    min_friedman_p,
    min_wilcoxon_p_adjusted,
    participants_needed,
    wilcoxon_pairs,
    wilson_interval,
)

SUCCESS_MEASURES = (
    ("full", "full success"),
    ("partial", "full or partial"),
    ("picked", "picked"),
    ("poured", "poured"),
    ("in_bin", "in bin"),
)
RAW_TLX_TITLE = "Raw TLX (mean of the 6 scales)"
TLX_MEASURES = tuple((f"tlx_{k}", title) for k, title, _ in TLX_SCALES) + (("tlx_raw", RAW_TLX_TITLE),)
LIKERT_MEASURES = tuple((f"likert_{k}", k) for k in LIKERT_KEYS)
TIME_KEY = "completion_time"  # of full successes: same tests as success, on per-participant medians
TIME_TITLE = "completion time of full successes (s, per-participant median)"


@dataclass
class StudyData:
    interfaces: list[str]  # baseline first, then the maps in the protocol's order
    # trial-level success indicators: interface -> measure -> [(participant, 0/1)]
    trials: dict[str, dict[str, list[tuple[int, int]]]]
    # questionnaire answers: interface -> measure -> {participant: value}
    answers: dict[str, dict[str, dict[int, float]]]
    participants: list[int]
    missing_outcomes: dict[str, int]
    warnings: list[str] = field(default_factory=list)
    # elapsed_s of full successes: interface -> [(participant, s)]
    times: dict[str, list[tuple[int, float]]] = field(default_factory=dict)
    no_input: dict[str, int] = field(default_factory=dict)  # interface -> runs without input (skipped)
    # trials the experimenter ended (reported apart, not scored): interface -> their outcomes
    ended_by_experimenter: dict[str, list[str]] = field(default_factory=dict)


@dataclass(frozen=True)
class RateSummary:
    rates: dict[int, float]  # participant -> rate over their scored trials
    mean: float  # mean over participants
    lo: float  # 95 % t-interval over participants (nan with fewer than two)
    hi: float


@dataclass
class Analysis:
    report: Path
    figures: list[Path]
    success: dict[str, dict[str, tuple[int, int]]]  # pooled: interface -> measure -> (successes, trials)
    success_rates: dict[str, dict[str, RateSummary]]  # per participant: interface -> measure -> summary
    friedman: dict[str, FriedmanResult]  # measure -> the default omnibus test
    wilcoxon: dict[str, list[WilcoxonPair]]  # only measures whose Friedman test is significant
    kruskal: dict[str, KruskalResult]  # the paper's omnibus test
    dunn: dict[str, list[DunnPair]]  # only measures whose Kruskal–Wallis test is significant
    data: StudyData
    warnings: list[str] = field(default_factory=list)  # the data's, then the statistics'


def _indicators(row: dict[str, str]) -> dict[str, int]:
    """0/1 per success measure from an outcomes.csv row; measures without data are absent."""
    out: dict[str, int] = {}
    outcome = row.get("outcome", "")
    if outcome in ("full", "partial", "failure"):
        out["full"] = int(outcome == "full")
        out["partial"] = int(outcome in ("full", "partial"))
    for key in SUBTASKS:
        if row.get(key, "") in ("0", "1"):
            out[key] = int(row[key])
    return out


def load_study(study_dir: str | Path, phase: str = TESTING) -> StudyData:
    """Everything `analyze` needs; `phase` = "testing", "training" or "all" for the success data."""
    found = participants(study_dir)
    if not found:
        raise FileNotFoundError(f"{study_dir} has no participant_<id> folders")
    data = StudyData([], {}, {}, [], {})
    for pid, folder in found:
        if not folder.schedule.is_file():
            data.warnings.append(f"participant {pid}: no schedule.json, skipped")
            continue
        schedule: Schedule = load_schedule(folder.schedule)
        data.participants.append(pid)
        for name in ([schedule.config.baseline] if schedule.config.baseline else []) + list(
            schedule.config.maps
        ):
            if name not in data.interfaces:
                data.interfaces.append(name)
        by_number = {t.number: t for t in schedule.trials}
        if folder.outcomes.is_file():
            for row in read_outcomes(folder.outcomes):
                _add_outcome(data, pid, by_number, row, phase)
        else:
            data.warnings.append(f"participant {pid}: no outcomes.csv")
        if folder.questionnaire.is_file():
            for r in read_responses(folder.questionnaire):
                _add_response(data, pid, schedule, r)
        else:
            data.warnings.append(f"participant {pid}: no questionnaire.csv")
    return data


def _add_outcome(data: StudyData, pid: int, by_number: Mapping[int, Trial], row: dict[str, str],
                 phase: str) -> None:
    """One outcomes.csv row into `data`: scored, or counted apart (no input, ended by hand)."""
    try:
        trial = by_number[int(row["trial"])]
    except (KeyError, ValueError):
        data.warnings.append(f"participant {pid}: outcome row for unknown trial {row.get('trial')!r}")
        return
    if row["interface"] != trial.interface:
        data.warnings.append(
            f"participant {pid}, trial {trial.number}: outcomes.csv says "
            f"{row['interface']!r}, schedule says {trial.interface!r}"
        )
    if phase != "all" and trial.phase != phase:
        return
    if row.get("outcome") == NO_INPUT:  # not a trial: run again
        data.no_input[trial.interface] = data.no_input.get(trial.interface, 0) + 1
        return
    if row.get("ended_by") == "experimenter":
        data.ended_by_experimenter.setdefault(trial.interface, []).append(row.get("outcome") or MISSING)
        return
    if row.get("outcome") == "full":
        with contextlib.suppress(KeyError, ValueError):
            data.times.setdefault(trial.interface, []).append((pid, float(row["elapsed_s"])))
    if row.get("outcome", MISSING) not in ("full", "partial", "failure"):
        data.missing_outcomes[trial.interface] = data.missing_outcomes.get(trial.interface, 0) + 1
    for key, value in _indicators(row).items():
        data.trials.setdefault(trial.interface, {}).setdefault(key, []).append((pid, value))


def _add_response(data: StudyData, pid: int, schedule: Schedule, r) -> None:
    """One questionnaire.csv answer into `data`, its interface resolved through the schedule."""
    try:
        interface = schedule.interface_of(r.label)
    except KeyError as err:
        data.warnings.append(f"participant {pid}: {err}")
        return
    if r.interface and r.interface != interface:
        data.warnings.append(
            f"participant {pid}, label {r.label}: questionnaire.csv says "
            f"{r.interface!r}, schedule says {interface!r}"
        )
    values = {f"tlx_{k}": r.tlx[k] for k in TLX_KEYS} | {"tlx_raw": r.tlx_raw}
    values |= {f"likert_{k}": r.likert[k] for k in LIKERT_KEYS}
    for key, value in values.items():
        data.answers.setdefault(interface, {}).setdefault(key, {})[pid] = float(value)


def _by_participant(pairs: Sequence[tuple[int, float]]) -> dict[int, list[float]]:
    by: dict[int, list[float]] = {}
    for pid, v in pairs:
        by.setdefault(pid, []).append(v)
    return dict(sorted(by.items()))


def _completion_and_excluded(data: StudyData, names: Sequence[str], show: Mapping[str, str],
                             phase: str) -> list[str]:
    """The completion-time table and the trials left out of the scores (no input, ended by hand)."""
    lines = [
        "## Completion time (full successes)",
        "",
        "Seconds from the clock's start (the stick's first move) to the end, over the full successes "
        "(trials ended by the experimenter excluded): median [IQR] over the trials, and the number of "
        "participants with one. The within-subjects tests (Friedman, then Wilcoxon) use each "
        "participant's median, complete cases only, as for success.",
        "",
    ]
    lines += _table(["interface", "trials", "median [IQR] (s)", "participants"], [
        [show[i], str(len(data.times.get(i, []))), _median_iqr(t for _, t in data.times.get(i, [])),
         str(len(_by_participant(data.times.get(i, []))))] for i in names])
    scope = ("Of all trials (both phases), like every table above. " if phase == "all" else
             f"Of the {phase} trials, like every table above (`--phase all`: both phases). ")
    lines += [
        "## Trials not scored",
        "",
        scope + "*no input*: runs in which the stick never left the dead zone or the joystick went silent "
        "(each was run again; skipped). *ended by the experimenter*: trials the experimenter ended "
        "(`e`) and did not redo, with the monitor's outcomes; left out of every score above.",
        "",
    ]
    lines += _table(["interface", "no input", "ended by the experimenter", "their outcomes"], [
        [show[i], str(data.no_input.get(i, 0)), str(len(data.ended_by_experimenter.get(i, []))),
         ", ".join(data.ended_by_experimenter.get(i, [])) or "–"] for i in names])
    return lines


def per_participant_rates(pairs: Sequence[tuple[int, int]]) -> dict[int, float]:
    """participant -> mean of their 0/1 indicators (participants without a scored trial absent)."""
    by: dict[int, list[int]] = {}
    for pid, v in pairs:
        by.setdefault(pid, []).append(v)
    return {pid: float(np.mean(v)) for pid, v in sorted(by.items())}


def _pct(x: float) -> str:
    return f"{x:.0%}" if math.isfinite(x) else "–"


def _num(x: float, fmt: str = ".2f") -> str:
    return format(x, fmt) if math.isfinite(x) else "–"


def sample_size_warnings(
    friedmans: Mapping[str, FriedmanResult], k: int, *, adjust: str, alpha: float
) -> list[str]:
    """Warnings for too few complete participants (smallest n over the measures)."""
    if not friedmans:
        return []
    n = min(r.n for r in friedmans.values())
    pairs = k * (k - 1) // 2
    out = []
    if n < MIN_PARTICIPANTS:
        out.append(
            f"only {n} participant(s) with data for every interface (fewer than {MIN_PARTICIPANTS}): "
            "the p-values of every test in this report (Friedman, Wilcoxon, Kruskal–Wallis, Dunn) "
            "rest on too few people to mean much; read the tables as descriptive"
        )
    if k >= 3:
        min_f = min_friedman_p(n, k)
        if not (min_f < alpha):
            out.append(
                f"with {n} complete participant(s) and {k} interfaces Friedman's test cannot reach "
                f"p < {alpha:g} at all (smallest possible p = {_num(min_f, '.3g')})"
            )
    min_w = min_wilcoxon_p_adjusted(n, pairs, adjust)
    if k >= 2 and not (min_w < alpha):
        need = participants_needed(alpha, k, adjust)
        out.append(
            f"with {n} complete participant(s) no pairwise Wilcoxon test can reach adjusted p < {alpha:g} "
            f"({adjust} over {pairs} pair(s); smallest possible = {_num(min_w, '.3g')}); "
            f"at least {need} complete participants are needed"
        )
    dropped = {key: r.dropped for key, r in friedmans.items() if r.dropped}
    if dropped:
        worst = max(dropped.values())
        out.append(
            f"{len(dropped)} measure(s) lost up to {worst} participant(s) in the within-subjects tests "
            "for lack of a score on every interface (column 'dropped')"
        )
    return out


def _median_iqr(v: Sequence[float]) -> str:
    v = np.asarray(list(v), dtype=float)
    if not v.size:
        return "–"
    q1, med, q3 = (round(float(x), 1) for x in np.percentile(v, [25, 50, 75]))
    return f"{med:g} [{q1:g}–{q3:g}]"


def _p(p: float) -> str:
    if not math.isfinite(p):
        return "–"
    return "< 0.001" if p < 0.001 else f"{p:.3f}"


def _json_safe(value: Any) -> Any:
    """NaN/inf -> None (strict JSON has no NaN)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    return value


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    return [
        "| " + " | ".join(header) + " |",
        "|" + "---|" * len(header),
        *("| " + " | ".join(r) + " |" for r in rows),
        "",
    ]


@dataclass(frozen=True)
class _Setting:
    """What every section of the report needs: the run's options and the interfaces' names."""

    study_dir: Path
    phase: str
    adjust: str
    alpha: float
    names: list[str]
    show: dict[str, str]  # interface -> the name the report shows

    @property
    def n_pairs(self) -> int:
        return len(self.names) * (len(self.names) - 1) // 2


Measure = tuple[str, str, dict[str, dict[int, float]]]  # key, title, interface -> {participant: score}


@dataclass(frozen=True)
class _Tests:
    fr: dict[str, FriedmanResult]
    wx: dict[str, list[WilcoxonPair]]
    kw: dict[str, KruskalResult]
    posthoc: dict[str, list[DunnPair]]


def analyze(
    study_dir: str | Path,
    out_dir: str | Path,
    *,
    phase: str = TESTING,
    adjust: str = "holm",
    alpha: float = ALPHA,
) -> Analysis:
    """Write report.md, stats.json and the PNGs to `out_dir`; return what they contain."""
    data = load_study(study_dir, phase)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    names = data.interfaces
    s = _Setting(Path(study_dir), phase, adjust, alpha, names, {i: plots.display_name(i) for i in names})
    success = _pooled_success(data, names)
    success_rates = _success_rates(data, names)
    time_scores = _time_scores(data, names)
    measures = _measures(data, names, success_rates, time_scores)
    tests = _run_tests(measures, names, adjust, alpha)
    # Completion time needs a full success on every interface: its own column 'dropped' says so.
    stat_warnings = sample_size_warnings({k: r for k, r in tests.fr.items() if k != TIME_KEY}, len(names),
                                         adjust=adjust, alpha=alpha)
    warnings = [*data.warnings, *stat_warnings]
    figures = _figures(data, success_rates, s, out)
    lines = [
        *_intro_lines(data, s, warnings),
        *_success_lines(data, success, success_rates, s),
        *_completion_and_excluded(data, names, s.show, s.phase),
        *_questionnaire_lines(data, s),
        *_friedman_lines(measures, tests, s),
        *_kruskal_lines(measures, tests, s),
    ]
    report = out / "report.md"
    report.write_text("\n".join(lines))
    stats_doc = _stats_doc(data, s, success, success_rates, time_scores, tests, warnings)
    (out / "stats.json").write_text(json.dumps(_json_safe(stats_doc), indent=2) + "\n")
    return Analysis(report, figures, success, success_rates, tests.fr, tests.wx, tests.kw, tests.posthoc,
                    data, warnings)


def _pooled_success(data: StudyData, names: Sequence[str]) -> dict[str, dict[str, tuple[int, int]]]:
    """interface -> measure -> (successes, trials), pooled over participants."""
    return {
        i: {
            key: (
                sum(v for _, v in data.trials.get(i, {}).get(key, [])),
                len(data.trials.get(i, {}).get(key, [])),
            )
            for key, _ in SUCCESS_MEASURES
        }
        for i in names
    }


def _success_rates(data: StudyData, names: Sequence[str]) -> dict[str, dict[str, RateSummary]]:
    success_rates: dict[str, dict[str, RateSummary]] = {}
    for i in names:
        success_rates[i] = {}
        for key, _ in SUCCESS_MEASURES:
            rates = per_participant_rates(data.trials.get(i, {}).get(key, []))
            success_rates[i][key] = RateSummary(rates, *mean_ci(list(rates.values())))
    return success_rates


def _time_scores(data: StudyData, names: Sequence[str]) -> dict[str, dict[int, float]]:
    """interface -> participant -> median completion time of their full successes."""
    return {i: {p: float(np.median(v)) for p, v in _by_participant(data.times.get(i, [])).items()}
            for i in names}


def _measures(data: StudyData, names: Sequence[str], success_rates: dict[str, dict[str, RateSummary]],
              time_scores: dict[str, dict[int, float]]) -> list[Measure]:
    """Every measure the tests run on, one score per participant and interface."""
    measures: list[Measure] = []
    for key, title in SUCCESS_MEASURES:
        measures.append(
            (
                f"success_{key}",
                f"success: {title} (per-participant rate)",
                {i: success_rates[i][key].rates for i in names},
            )
        )
    measures.append((TIME_KEY, TIME_TITLE, time_scores))
    for key, title in (*TLX_MEASURES, *LIKERT_MEASURES):
        measures.append((key, title, {i: dict(data.answers.get(i, {}).get(key, {})) for i in names}))
    return measures


def _run_tests(measures: Sequence[Measure], names: Sequence[str], adjust: str, alpha: float) -> _Tests:
    """Friedman (then Wilcoxon where significant) and Kruskal–Wallis (then Dunn where significant)."""
    fr = {key: friedman(scores, names) for key, _, scores in measures}
    wx = {
        key: wilcoxon_pairs(scores, names, adjust=adjust, alpha=alpha)
        for key, _, scores in measures
        if fr[key].significant(alpha)
    }
    kw = {key: kruskal({i: list(v.values()) for i, v in scores.items()}) for key, _, scores in measures}
    posthoc = {
        key: dunn({i: list(v.values()) for i, v in scores.items()}, adjust=adjust, alpha=alpha)
        for key, _, scores in measures
        if kw[key].significant(alpha)
    }
    return _Tests(fr, wx, kw, posthoc)


def _figures(data: StudyData, success_rates: dict[str, dict[str, RateSummary]], s: _Setting,
             out: Path) -> list[Path]:
    names = s.names
    tlx_values = {
        i: {k: list(data.answers.get(i, {}).get(f"tlx_{k}", {}).values()) for k in TLX_KEYS}
        | {"raw": list(data.answers.get(i, {}).get("tlx_raw", {}).values())}
        for i in names
    }
    likert_values = {
        i: {k: list(data.answers.get(i, {}).get(f"likert_{k}", {}).values()) for k in LIKERT_KEYS}
        for i in names
    }
    return [
        plots.tlx_violins(
            tlx_values,
            [(k, t) for k, t, _ in TLX_SCALES] + [("raw", RAW_TLX_TITLE)],
            out / "nasa_tlx_violins.png",
        ),
        plots.likert_bars(likert_values, LIKERT_ITEMS, out / "likert.png"),
        plots.participant_success_bars(
            {
                i: {key: list(success_rates[i][key].rates.values()) for key, _ in SUCCESS_MEASURES}
                for i in names
            },
            SUCCESS_MEASURES,
            out / "success_rates.png",
            title=f"success per interface ({s.phase} trials): mean of per-participant rates",
        ),
    ]


def _intro_lines(data: StudyData, s: _Setting, warnings: Sequence[str]) -> list[str]:
    lines = [
        "# User study report",
        "",
        f"Study folder: `{s.study_dir}`; {len(data.participants)} participant(s), every one meant to "
        f"use every interface (a within-subjects design); success over **{s.phase}** trials; tests at "
        f"p < {s.alpha:g}; post-hoc p-values adjusted with **{s.adjust}** over the {s.n_pairs} pairs of "
        "each measure.",
        "",
        "Interfaces: "
        + ", ".join(s.show[i] for i in s.names)
        + " (blind labels resolved through each participant's schedule.json).",
        "",
    ]
    if warnings:
        lines += ["## Warnings", "", *(f"- {w}" for w in warnings), ""]
    return lines


def _success_lines(data: StudyData, success: dict[str, dict[str, tuple[int, int]]],
                   success_rates: dict[str, dict[str, RateSummary]], s: _Setting) -> list[str]:
    """The per-participant success table, then the pooled one (for reference)."""
    lines = [
        "## Success rates (per participant)",
        "",
        f"Each participant's rate over their {s.phase} trials, then the mean over participants with a "
        "95 % t-interval over participants (clipped to 0–100 %); n = participants with a scored trial "
        "for that measure.",
        "",
    ]
    rows = []
    for i in s.names:
        cells = [s.show[i]]
        for key, _ in SUCCESS_MEASURES:
            r = success_rates[i][key]
            interval = f" ({_pct(r.lo)}–{_pct(r.hi)})" if math.isfinite(r.lo) else ""
            cells.append(f"{_pct(r.mean)}{interval}, n = {len(r.rates)}" if r.rates else "–")
        rows.append(cells)
    lines += _table(["interface", *(f"{t}: mean (95 % CI)" for _, t in SUCCESS_MEASURES)], rows)
    lines += [
        "![success rates](success_rates.png)",
        "",
        "### Pooled trials (Wilson intervals)",
        "",
        "k/n trials pooled over participants, rate and 95 % Wilson interval. Pooling treats a "
        "participant's trials as independent, which they are not, so these intervals are too narrow; "
        "for reference only.",
        "",
    ]
    rows = []
    for i in s.names:
        cells = [s.show[i], str(success[i]["full"][1]), str(data.missing_outcomes.get(i, 0))]
        for key, _ in SUCCESS_MEASURES:
            k, n = success[i][key]
            lo, hi = wilson_interval(k, n)
            cells.append(f"{k}/{n} ({k / n:.0%}, {lo:.0%}–{hi:.0%})" if n else "–")
        rows.append(cells)
    return lines + _table(
        ["interface", "scored trials", "no outcome", *(f"{t} (pooled)" for _, t in SUCCESS_MEASURES)], rows
    )


def _questionnaire_lines(data: StudyData, s: _Setting) -> list[str]:
    """The NASA-TLX and Likert tables (median [IQR] over participants)."""
    lines = [
        "## NASA-TLX",
        "",
        "Median [IQR] over participants. Each scale 0 = very low .. 100 = very high, except "
        "Performance: 0 = perfect .. 100 = failure; lower is better on every scale. Raw TLX = each "
        "participant's unweighted mean of the six scales.",
        "",
    ]
    lines += _table(
        ["interface", *(f"{t}: median [IQR]" for _, t in TLX_MEASURES)],
        [
            [s.show[i], *(_median_iqr(data.answers.get(i, {}).get(k, {}).values()) for k, _ in TLX_MEASURES)]
            for i in s.names
        ],
    )
    lines += [
        "![NASA-TLX](nasa_tlx_violins.png)",
        "",
        "## Likert items",
        "",
        "Median [IQR] over participants, 1 = strongly disagree .. 7 = strongly agree.",
        "",
    ]
    lines += _table(
        ["interface", *(f"{k}: median [IQR]" for k in LIKERT_KEYS)],
        [
            [s.show[i],
             *(_median_iqr(data.answers.get(i, {}).get(k, {}).values()) for k, _ in LIKERT_MEASURES)]
            for i in s.names
        ],
    )
    return lines + [*(f"- **{k}**: {text}" for k, text in LIKERT_ITEMS), "", "![Likert](likert.png)", ""]


def _yes(significant: bool) -> str:
    return "**yes**" if significant else "no"


def _friedman_lines(measures: Sequence[Measure], tests: _Tests, s: _Setting) -> list[str]:
    """The default analysis: Friedman per measure, then its Wilcoxon post-hoc tests."""
    fr, alpha = tests.fr, s.alpha
    lines = [
        "## Friedman test (within subjects, the default analysis)",
        "",
        "One score per participant and interface (success: the participant's rate; questionnaires: "
        "their answer), complete cases only: a participant without a score for some interface is left "
        "out of that measure (column *dropped*). *smallest p*: the lowest p-value the test can give "
        f"with n participants and {len(s.names)} interfaces.",
        "",
    ]
    lines += _table(
        ["measure", "n", "dropped", "χ²", "df", "p", "smallest p", f"p < {alpha:g}"],
        [
            [
                title,
                str(fr[key].n),
                str(fr[key].dropped),
                _num(fr[key].chi2),
                str(fr[key].df),
                _p(fr[key].p) + (f" ({fr[key].note})" if fr[key].note else ""),
                _num(fr[key].min_p, ".3g"),
                _yes(fr[key].significant(alpha)),
            ]
            for key, title, _ in measures
        ],
    )
    return lines + _wilcoxon_lines(measures, tests.wx, s)


def _wilcoxon_lines(measures: Sequence[Measure], wx: dict[str, list[WilcoxonPair]], s: _Setting) -> list[str]:
    show, alpha = s.show, s.alpha
    lines = [
        "## Wilcoxon signed-rank post-hoc (within subjects)",
        "",
        f"Pairwise, on the same complete cases, {s.adjust}-adjusted over the {s.n_pairs} pairs; only for "
        f"measures whose Friedman test has p < {alpha:g}. *median a − b*: the median over participants "
        "of the first interface's score minus the second's; *n ≠ 0*: participants who scored the two "
        "differently (the test's sample).",
        "",
    ]
    if not wx:
        return lines + [f"No measure's Friedman test has p < {alpha:g}: no post-hoc tests.", ""]
    titles = {key: title for key, title, _ in measures}
    lines += _table(
        ["measure", "pair", "n ≠ 0", "median a − b", "W", "p", "p adj", f"p adj < {alpha:g}"],
        [
            [
                titles[key],
                f"{show[q.a]} vs {show[q.b]}",
                str(q.nonzero),
                f"{q.median_diff:+.3g}",
                _num(q.w, "g"),
                _p(q.p),
                _p(q.p_adj),
                _yes(q.significant),
            ]
            for key, pairs in wx.items()
            for q in pairs
        ],
    )
    return lines + _significant_pairs(wx, titles, show)


def _significant_pairs(pairs: Mapping[str, Sequence[WilcoxonPair | DunnPair]], titles: Mapping[str, str],
                       show: Mapping[str, str]) -> list[str]:
    sig = [
        f"{titles[k]}: {show[q.a]} vs {show[q.b]} (p adj {_p(q.p_adj)})"
        for k, v in pairs.items()
        for q in v
        if q.significant
    ]
    return ["Significant pairs: " + ("; ".join(sig) if sig else "none"), ""]


def _kruskal_lines(measures: Sequence[Measure], tests: _Tests, s: _Setting) -> list[str]:
    """The paper's analysis: Kruskal–Wallis per measure, then its Dunn post-hoc tests."""
    kw, alpha = tests.kw, s.alpha
    lines = [
        "## Kruskal–Wallis (the paper's analysis)",
        "",
        "As in the paper; treats interfaces as independent groups, which this within-subjects design "
        "is not (the same participants are in every group), so these p-values are for comparison with "
        "the paper, not the analysis of record. Every participant with data counts (not only complete "
        "cases); success uses per-participant rates.",
        "",
    ]
    lines += _table(
        ["measure", "N", "H", "df", "p", f"p < {alpha:g}"],
        [
            [
                title,
                str(kw[key].n),
                "–" if math.isnan(kw[key].h) else f"{kw[key].h:.2f}",
                str(kw[key].df),
                _p(kw[key].p) + (f" ({kw[key].note})" if kw[key].note else ""),
                _yes(kw[key].significant(alpha)),
            ]
            for key, title, _ in measures
        ],
    )
    return lines + _dunn_lines(measures, tests.posthoc, s)


def _dunn_lines(measures: Sequence[Measure], posthoc: dict[str, list[DunnPair]], s: _Setting) -> list[str]:
    show, alpha = s.show, s.alpha
    lines = [
        "## Dunn post-hoc (the paper's analysis)",
        "",
        f"Tie-corrected, {s.adjust}-adjusted; only for measures whose Kruskal–Wallis test has p < {alpha:g}. "
        "Independent groups, as in the paper. z > 0: the first interface ranks higher.",
        "",
    ]
    if not posthoc:
        return lines + [f"No measure's Kruskal–Wallis test has p < {alpha:g}: no post-hoc tests.", ""]
    titles = {key: title for key, title, _ in measures}
    lines += _table(
        ["measure", "pair", "z", "p", "p adj", f"p adj < {alpha:g}"],
        [
            [
                titles[key],
                f"{show[pair.a]} vs {show[pair.b]}",
                f"{pair.z:+.2f}",
                _p(pair.p),
                _p(pair.p_adj),
                _yes(pair.significant),
            ]
            for key, pairs in posthoc.items()
            for pair in pairs
        ],
    )
    return lines + _significant_pairs(posthoc, titles, show)


def _stats_doc(data: StudyData, s: _Setting, success: dict[str, dict[str, tuple[int, int]]],
               success_rates: dict[str, dict[str, RateSummary]], time_scores: dict[str, dict[int, float]],
               tests: _Tests, warnings: list[str]) -> dict[str, Any]:
    """stats.json: every figure of the report, machine-readable."""
    names = s.names
    return {
        "phase": s.phase,
        "adjust": s.adjust,
        "alpha": s.alpha,
        "interfaces": names,
        "participants": data.participants,
        "success_pooled": {i: {k: list(v) for k, v in success[i].items()} for i in names},
        "success_per_participant": {
            i: {
                k: {"rates": {str(p): r for p, r in v.rates.items()}, "mean": v.mean, "lo": v.lo, "hi": v.hi}
                for k, v in success_rates[i].items()
            }
            for i in names
        },
        "friedman": {k: r.__dict__ for k, r in tests.fr.items()},
        "wilcoxon": {k: [p.__dict__ for p in v] for k, v in tests.wx.items()},
        "kruskal": {k: {"h": r.h, "p": r.p, "df": r.df, "n": r.n, "note": r.note}
                    for k, r in tests.kw.items()},
        "dunn": {k: [p.__dict__ for p in v] for k, v in tests.posthoc.items()},
        "completion_time_s": {i: {"trials": [t for _, t in data.times.get(i, [])],
                                  "per_participant_median": {str(p): v for p, v in time_scores[i].items()}}
                              for i in names},
        "not_scored": {i: {"no_input": data.no_input.get(i, 0),
                           "ended_by_experimenter": data.ended_by_experimenter.get(i, [])} for i in names},
        "warnings": warnings,
    }
