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
from actionmap_teleop.study.protocol import TESTING, Schedule, load_schedule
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
    interfaces: list[str] = []
    trials: dict[str, dict[str, list[tuple[int, int]]]] = {}
    answers: dict[str, dict[str, dict[int, float]]] = {}
    missing: dict[str, int] = {}
    warnings: list[str] = []
    times: dict[str, list[tuple[int, float]]] = {}
    no_input: dict[str, int] = {}
    by_experimenter: dict[str, list[str]] = {}
    ids = []
    for pid, folder in found:
        if not folder.schedule.is_file():
            warnings.append(f"participant {pid}: no schedule.json, skipped")
            continue
        schedule: Schedule = load_schedule(folder.schedule)
        ids.append(pid)
        for name in ([schedule.config.baseline] if schedule.config.baseline else []) + list(
            schedule.config.maps
        ):
            if name not in interfaces:
                interfaces.append(name)
        by_number = {t.number: t for t in schedule.trials}
        if folder.outcomes.is_file():
            for row in read_outcomes(folder.outcomes):
                try:
                    trial = by_number[int(row["trial"])]
                except (KeyError, ValueError):
                    warnings.append(f"participant {pid}: outcome row for unknown trial {row.get('trial')!r}")
                    continue
                if row["interface"] != trial.interface:
                    warnings.append(
                        f"participant {pid}, trial {trial.number}: outcomes.csv says "
                        f"{row['interface']!r}, schedule says {trial.interface!r}"
                    )
                if phase != "all" and trial.phase != phase:
                    continue
                if row.get("outcome") == NO_INPUT:  # not a trial: run again
                    no_input[trial.interface] = no_input.get(trial.interface, 0) + 1
                    continue
                if row.get("ended_by") == "experimenter":
                    by_experimenter.setdefault(trial.interface, []).append(row.get("outcome") or MISSING)
                    continue
                if row.get("outcome") == "full":
                    with contextlib.suppress(KeyError, ValueError):
                        times.setdefault(trial.interface, []).append((pid, float(row["elapsed_s"])))
                if row.get("outcome", MISSING) not in ("full", "partial", "failure"):
                    missing[trial.interface] = missing.get(trial.interface, 0) + 1
                for key, value in _indicators(row).items():
                    trials.setdefault(trial.interface, {}).setdefault(key, []).append((pid, value))
        else:
            warnings.append(f"participant {pid}: no outcomes.csv")
        if folder.questionnaire.is_file():
            for r in read_responses(folder.questionnaire):
                try:
                    interface = schedule.interface_of(r.label)
                except KeyError as err:
                    warnings.append(f"participant {pid}: {err}")
                    continue
                if r.interface and r.interface != interface:
                    warnings.append(
                        f"participant {pid}, label {r.label}: questionnaire.csv says "
                        f"{r.interface!r}, schedule says {interface!r}"
                    )
                values = {f"tlx_{k}": r.tlx[k] for k in TLX_KEYS} | {"tlx_raw": r.tlx_raw}
                values |= {f"likert_{k}": r.likert[k] for k in LIKERT_KEYS}
                for key, value in values.items():
                    answers.setdefault(interface, {}).setdefault(key, {})[pid] = float(value)
        else:
            warnings.append(f"participant {pid}: no questionnaire.csv")
    return StudyData(interfaces, trials, answers, ids, missing, warnings, times, no_input, by_experimenter)


def _by_participant(pairs: Sequence[tuple[int, float]]) -> dict[int, list[float]]:
    by: dict[int, list[float]] = {}
    for pid, v in pairs:
        by.setdefault(pid, []).append(v)
    return dict(sorted(by.items()))


def _completion_and_excluded(data: StudyData, names: Sequence[str], show: Mapping[str, str]) -> list[str]:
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
    lines += [
        "## Trials not scored",
        "",
        "*no input*: runs in which the stick never left the dead zone or the joystick went silent "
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
    show = {i: plots.display_name(i) for i in names}
    n_pairs = len(names) * (len(names) - 1) // 2

    success = {
        i: {
            key: (
                sum(v for _, v in data.trials.get(i, {}).get(key, [])),
                len(data.trials.get(i, {}).get(key, [])),
            )
            for key, _ in SUCCESS_MEASURES
        }
        for i in names
    }
    success_rates: dict[str, dict[str, RateSummary]] = {}
    for i in names:
        success_rates[i] = {}
        for key, _ in SUCCESS_MEASURES:
            rates = per_participant_rates(data.trials.get(i, {}).get(key, []))
            success_rates[i][key] = RateSummary(rates, *mean_ci(list(rates.values())))

    # measure key -> (title, interface -> {participant: score})
    measures: list[tuple[str, str, dict[str, dict[int, float]]]] = []
    for key, title in SUCCESS_MEASURES:
        measures.append(
            (
                f"success_{key}",
                f"success: {title} (per-participant rate)",
                {i: success_rates[i][key].rates for i in names},
            )
        )
    time_scores = {i: {p: float(np.median(v)) for p, v in _by_participant(data.times.get(i, [])).items()}
                   for i in names}
    measures.append((TIME_KEY, TIME_TITLE, time_scores))
    for key, title in (*TLX_MEASURES, *LIKERT_MEASURES):
        measures.append((key, title, {i: dict(data.answers.get(i, {}).get(key, {})) for i in names}))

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
    # Completion time needs a full success on every interface: its own column 'dropped' says so.
    stat_warnings = sample_size_warnings({k: r for k, r in fr.items() if k != TIME_KEY}, len(names),
                                         adjust=adjust, alpha=alpha)
    warnings = [*data.warnings, *stat_warnings]

    tlx_values = {
        i: {k: list(data.answers.get(i, {}).get(f"tlx_{k}", {}).values()) for k in TLX_KEYS}
        | {"raw": list(data.answers.get(i, {}).get("tlx_raw", {}).values())}
        for i in names
    }
    likert_values = {
        i: {k: list(data.answers.get(i, {}).get(f"likert_{k}", {}).values()) for k in LIKERT_KEYS}
        for i in names
    }
    figures = [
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
            title=f"success per interface ({phase} trials): mean of per-participant rates",
        ),
    ]

    lines = [
        "# User study report",
        "",
        f"Study folder: `{Path(study_dir)}`; {len(data.participants)} participant(s), every one meant to "
        f"use every interface (a within-subjects design); success over **{phase}** trials; tests at "
        f"p < {alpha:g}; post-hoc p-values adjusted with **{adjust}** over the {n_pairs} pairs of "
        "each measure.",
        "",
        "Interfaces: "
        + ", ".join(show[i] for i in names)
        + " (blind labels resolved through each participant's schedule.json).",
        "",
    ]
    if warnings:
        lines += ["## Warnings", "", *(f"- {w}" for w in warnings), ""]
    lines += [
        "## Success rates (per participant)",
        "",
        f"Each participant's rate over their {phase} trials, then the mean over participants with a "
        "95 % t-interval over participants (clipped to 0–100 %); n = participants with a scored trial "
        "for that measure.",
        "",
    ]
    rows = []
    for i in names:
        cells = [show[i]]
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
    for i in names:
        cells = [show[i], str(success[i]["full"][1]), str(data.missing_outcomes.get(i, 0))]
        for key, _ in SUCCESS_MEASURES:
            s, n = success[i][key]
            lo, hi = wilson_interval(s, n)
            cells.append(f"{s}/{n} ({s / n:.0%}, {lo:.0%}–{hi:.0%})" if n else "–")
        rows.append(cells)
    lines += _table(
        ["interface", "scored trials", "no outcome", *(f"{t} (pooled)" for _, t in SUCCESS_MEASURES)], rows
    )
    lines += _completion_and_excluded(data, names, show)
    lines += [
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
            [show[i], *(_median_iqr(data.answers.get(i, {}).get(k, {}).values()) for k, _ in TLX_MEASURES)]
            for i in names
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
            [show[i], *(_median_iqr(data.answers.get(i, {}).get(k, {}).values()) for k, _ in LIKERT_MEASURES)]
            for i in names
        ],
    )
    lines += [
        *(f"- **{k}**: {s}" for k, s in LIKERT_ITEMS),
        "",
        "![Likert](likert.png)",
        "",
        "## Friedman test (within subjects, the default analysis)",
        "",
        "One score per participant and interface (success: the participant's rate; questionnaires: "
        "their answer), complete cases only: a participant without a score for some interface is left "
        "out of that measure (column *dropped*). *smallest p*: the lowest p-value the test can give "
        f"with n participants and {len(names)} interfaces.",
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
                "**yes**" if fr[key].significant(alpha) else "no",
            ]
            for key, title, _ in measures
        ],
    )
    lines += [
        "## Wilcoxon signed-rank post-hoc (within subjects)",
        "",
        f"Pairwise, on the same complete cases, {adjust}-adjusted over the {n_pairs} pairs; only for "
        f"measures whose Friedman test has p < {alpha:g}. *median a − b*: the median over participants "
        "of the first interface's score minus the second's; *n ≠ 0*: participants who scored the two "
        "differently (the test's sample).",
        "",
    ]
    titles = {key: title for key, title, _ in measures}
    if wx:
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
                    "**yes**" if q.significant else "no",
                ]
                for key, pairs in wx.items()
                for q in pairs
            ],
        )
        sig = [
            f"{titles[k]}: {show[q.a]} vs {show[q.b]} (p adj {_p(q.p_adj)})"
            for k, v in wx.items()
            for q in v
            if q.significant
        ]
        lines += ["Significant pairs: " + ("; ".join(sig) if sig else "none"), ""]
    else:
        lines += [f"No measure's Friedman test has p < {alpha:g}: no post-hoc tests.", ""]
    lines += [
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
                "**yes**" if kw[key].significant(alpha) else "no",
            ]
            for key, title, _ in measures
        ],
    )
    lines += [
        "## Dunn post-hoc (the paper's analysis)",
        "",
        f"Tie-corrected, {adjust}-adjusted; only for measures whose Kruskal–Wallis test has p < {alpha:g}. "
        "Independent groups, as in the paper. z > 0: the first interface ranks higher.",
        "",
    ]
    if posthoc:
        lines += _table(
            ["measure", "pair", "z", "p", "p adj", f"p adj < {alpha:g}"],
            [
                [
                    titles[key],
                    f"{show[pair.a]} vs {show[pair.b]}",
                    f"{pair.z:+.2f}",
                    _p(pair.p),
                    _p(pair.p_adj),
                    "**yes**" if pair.significant else "no",
                ]
                for key, pairs in posthoc.items()
                for pair in pairs
            ],
        )
        sig = [
            f"{titles[k]}: {show[p.a]} vs {show[p.b]} (p adj {_p(p.p_adj)})"
            for k, v in posthoc.items()
            for p in v
            if p.significant
        ]
        lines += ["Significant pairs: " + ("; ".join(sig) if sig else "none"), ""]
    else:
        lines += [f"No measure's Kruskal–Wallis test has p < {alpha:g}: no post-hoc tests.", ""]
    report = out / "report.md"
    report.write_text("\n".join(lines))

    stats_doc: dict[str, Any] = {
        "phase": phase,
        "adjust": adjust,
        "alpha": alpha,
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
        "friedman": {k: r.__dict__ for k, r in fr.items()},
        "wilcoxon": {k: [p.__dict__ for p in v] for k, v in wx.items()},
        "kruskal": {k: {"h": r.h, "p": r.p, "df": r.df, "n": r.n, "note": r.note} for k, r in kw.items()},
        "dunn": {k: [p.__dict__ for p in v] for k, v in posthoc.items()},
        "completion_time_s": {i: {"trials": [t for _, t in data.times.get(i, [])],
                                  "per_participant_median": {str(p): v for p, v in time_scores[i].items()}}
                              for i in names},
        "not_scored": {i: {"no_input": data.no_input.get(i, 0),
                           "ended_by_experimenter": data.ended_by_experimenter.get(i, [])} for i in names},
        "warnings": warnings,
    }
    (out / "stats.json").write_text(json.dumps(_json_safe(stats_doc), indent=2) + "\n")
    return Analysis(report, figures, success, success_rates, fr, wx, kw, posthoc, data, warnings)
