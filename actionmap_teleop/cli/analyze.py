"""`analyze`: the user study's tables, tests and plots (Markdown + PNG).

    analyze STUDY_DIR [--out REPORT_DIR] [--phase testing|training|all] [--adjust holm|bonferroni|none]
    analyze --demo-data DIR [--participants 12] [--out REPORT_DIR]

Reads a folder written by `study` (participant_<id>/schedule.json, outcomes.csv,
questionnaire.csv) and writes report.md, stats.json and three PNGs. Every participant
uses every interface, so the tests are within subjects: Friedman's test on one score per
participant and interface (complete cases; the dropped are counted), then pairwise
Wilcoxon signed-rank tests (--adjust, Holm by default) only where Friedman is
significant. The paper's Kruskal–Wallis and Dunn tests follow, labelled as treating the
interfaces as independent groups, Dunn also only after a significant omnibus test.
Success rates are per participant (mean over participants, 95 % t-interval; pooled-trial
Wilson intervals are kept in a table labelled pooled); NASA-TLX and Likert tables show
medians [IQR]. Completion time of full successes: median [IQR] per interface, and the same
within-subjects tests on each participant's median. Runs marked no_input are skipped and
counted; trials ended by the experimenter are reported apart, not scored. Too few
participants for the tests to reach p < alpha (the smallest possible p is computed) is a
warning, on stderr and in the report. `--demo-data` first generates a synthetic study
folder in DIR (made-up data, for trying the analysis) and analyses that. Not a ROS node: it only reads files.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from actionmap_teleop.study.stats import ADJUSTMENTS, ALPHA


def parse_args(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="analyze", description=__doc__.split("\n\n")[0])
    parser.add_argument("study_dir", nargs="?", type=Path, help="the study folder")
    parser.add_argument("--out", type=Path, help="report folder (default: STUDY_DIR/report)")
    parser.add_argument(
        "--phase",
        choices=("testing", "training", "all"),
        default="testing",
        help="trials that count for success (default: testing)",
    )
    parser.add_argument(
        "--adjust",
        choices=ADJUSTMENTS,
        default="holm",
        help="multiple-comparison adjustment of the post-hoc p-values, Wilcoxon and Dunn (default: holm)",
    )
    parser.add_argument("--alpha", type=float, default=ALPHA, help="significance level (default 0.05)")
    parser.add_argument(
        "--demo-data",
        type=Path,
        metavar="DIR",
        help="generate a synthetic study folder in DIR and analyse it",
    )
    parser.add_argument("--participants", type=int, default=12, help="participants of --demo-data")
    parser.add_argument("--seed", type=int, default=0, help="seed of --demo-data")
    args = parser.parse_args(argv)
    if (args.study_dir is None) == (args.demo_data is None):
        parser.error("give a STUDY_DIR or --demo-data DIR (one of them)")
    if not 0.0 < args.alpha < 1.0:
        parser.error("--alpha must be in (0, 1)")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(sys.argv[1:] if argv is None else argv)
    from actionmap_teleop.study.report import analyze

    study_dir = args.study_dir
    try:
        if args.demo_data is not None:
            from actionmap_teleop.study.synthetic import generate_study

            study_dir = generate_study(args.demo_data, args.participants, seed=args.seed)
            print(f"synthetic study (made-up data): {study_dir}")
        result = analyze(
            study_dir,
            args.out or Path(study_dir) / "report",
            phase=args.phase,
            adjust=args.adjust,
            alpha=args.alpha,
        )
    except (FileNotFoundError, FileExistsError, ValueError) as err:
        print(f"analyze: {err}", file=sys.stderr)
        return 1
    print(f"report: {result.report}")
    for fig in result.figures:
        print(f"figure: {fig}")
    for warning in result.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    return 0
