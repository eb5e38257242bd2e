"""What dropping the EMA changed: eval_all's tables (RoboTasks9 as published) against the old
EMA-smoothed folders (γ = 0.2), and eval_all's generated sets against generated/ (both smoothed).

    python docs/results/ema_comparison.py [--new DIR ...] [--out FILE]

Reads only CSV tables (regression.csv, lipschitz.csv, linearization.csv) of the --new folders
(default eval_all/) and of the old ones; writes Markdown (default docs/results/ema_comparison.md).
"""

from __future__ import annotations

import argparse
import csv
import statistics as st
from collections import defaultdict
from pathlib import Path

HERE = Path(__file__).resolve().parent
OLD = {"pose": ["robotasks9_pose", "robotasks9_pose_pouring_scoop"], "joint": ["robotasks9_joint"],
       "generated": ["generated"]}
MAPS = ["SCL", "AE", "AE (Loss)", "SCN", "SCN (Loss)"]
LIPSCHITZ = {"L_bound": "product bound L", "L_jacobian": "ascent estimate", "M": "largest output M",
             "E": "oddness error E"}
NORMS = (0.1, 0.5, 1.0)


def rows(folders: list[Path], name: str) -> list[dict]:
    return [r for f in folders if (f / name).exists() for r in csv.DictReader(open(f / name))]


def space_of(dataset: str) -> str:
    return dataset.split(":")[0] if ":" in dataset else "generated"


def log_mse(folders: list[Path]) -> dict[tuple[str, str, str], list[float]]:
    """(space, task, map) → log10 test MSE per seed."""
    out: dict = defaultdict(list)
    for r in rows(folders, "regression.csv"):
        out[(space_of(r["dataset"]), r["dataset"].split(":")[-1], r["map"])].append(float(r["log10_mse"]))
    return out


def ranking(means: dict[str, float], moved: set[str] = frozenset()) -> str:
    order = sorted(means, key=means.get)
    return " > ".join(f"**{m}**" if m in moved else m for m in order)


def moved_maps(old: list[str], new: list[str]) -> set[str]:
    return {m for i, m in enumerate(new) if old[i] != m}


def regression_section(new: dict, old: dict) -> list[str]:
    lines = []
    for space in ("pose", "joint", "generated"):
        tasks = sorted({t for s, t, _ in new if s == space and all((s, t, m) in old for m in MAPS)})
        if not tasks:
            continue
        label = "generated sets (both smoothed, γ = 0.2)" if space == "generated" else f"{space} space"
        lines += [f"### {label}", "", "| task | EMA 0.2 (old) | "
                  + ("eval_all" if space == "generated" else "no EMA (published data)")
                  + " | log10 MSE change |",
                  "| --- | --- | --- | --- |"]
        for t in tasks:
            o = {m: st.mean(old[(space, t, m)]) for m in MAPS}
            n = {m: st.mean(new[(space, t, m)]) for m in MAPS}
            shift = [n[m] - o[m] for m in MAPS]
            moved = moved_maps(sorted(o, key=o.get), sorted(n, key=n.get))
            change = f"{min(shift):+.2f} to {max(shift):+.2f}"
            lines.append(f"| {t} | {ranking(o)} | {ranking(n, moved)} | {change} |")
        lines.append("")
        lines += per_map_lines(space, tasks, new, old)
    return lines


def per_map_lines(space: str, tasks: list[str], new: dict, old: dict) -> list[str]:
    """Per map: the mean shift over tasks, and on how many tasks it is best under each."""
    def best_count(table: dict, m: str) -> int:
        return sum(min(MAPS, key=lambda k: st.mean(table[(space, t, k)])) == m for t in tasks)

    def worst_count(table: dict, m: str) -> int:
        return sum(max(MAPS, key=lambda k: st.mean(table[(space, t, k)])) == m for t in tasks)

    lines = ["| map | mean shift (decades) | best on (EMA → new) | worst on (EMA → new) |",
             "| --- | --- | --- | --- |"]
    for m in MAPS:
        shift = st.mean(st.mean(new[(space, t, m)]) - st.mean(old[(space, t, m)]) for t in tasks)
        lines.append(f"| {m} | {shift:+.2f} | {best_count(old, m)} → {best_count(new, m)} of {len(tasks)} "
                     f"| {worst_count(old, m)} → {worst_count(new, m)} |")
    return lines + [""]


def lipschitz(folders: list[Path]) -> dict[tuple[str, str, str, str], dict]:
    return {(space_of(r["dataset"]), r["dataset"], r["map"], r["seed"]): r
            for r in rows(folders, "lipschitz.csv") if not r.get("lambda")}


def lipschitz_section(new: dict, old: dict) -> list[str]:
    lines = ["### Lipschitz figures, no EMA ÷ EMA (median over tasks and seeds)", "",
             "| space | map | " + " | ".join(LIPSCHITZ.values()) + " |",
             "| --- | --- | " + " | ".join("---" for _ in LIPSCHITZ) + " |"]
    for space in ("pose", "joint"):
        for m in MAPS:
            keys = [k for k in new if k[0] == space and k[2] == m and k in old]
            if not keys:
                continue
            cells = []
            for c in LIPSCHITZ:
                ratios = [float(new[k][c]) / float(old[k][c]) for k in keys if float(old[k][c]) > 0]
                cells.append(f"{st.median(ratios):.2f}×" if ratios else "0 (odd)")
            lines.append(f"| {space} | {m} | " + " | ".join(cells) + " |")
    return lines + [""]


def linearization_section(new: list[Path], old: list[Path]) -> list[str]:
    """The relative error of the first-order model, its range over the tasks, EMA → no EMA."""
    def ranges(folders: list[Path]) -> dict:
        out: dict = defaultdict(list)
        for r in rows(folders, "linearization.csv"):
            norm = round(float(r["action_norm"]), 3)
            if norm in NORMS:
                out[(space_of(r["dataset"]), r["map"], norm)].append(float(r["relative_error"]))
        return out

    n, o = ranges(new), ranges(old)
    lines = ["### Linearisation: relative error of f(x, 0) + J_a a, range over the tasks, EMA → no EMA",
             "", "| space | map | " + " | ".join(f"‖a‖ = {a:g}" for a in NORMS) + " |",
             "| --- | --- | " + " | ".join("---" for _ in NORMS) + " |"]
    for space in ("pose", "joint"):
        for m in MAPS[1:]:  # SCL is linear in a by construction
            if all((space, m, a) in n and (space, m, a) in o for a in NORMS):
                cells = [f"{span(o[(space, m, a)])} → {span(n[(space, m, a)])}" for a in NORMS]
                lines.append(f"| {space} | {m} | " + " | ".join(cells) + " |")
    return lines + [""]


def span(values: list[float]) -> str:
    def num(v: float) -> str:
        return f"{v:.2g}" if v < 10 else f"{v:.0f}"
    return f"{num(min(values))}–{num(max(values))}"


def shown(folder: Path) -> str:
    folder = folder.resolve()
    return str(folder.relative_to(HERE)) if folder.is_relative_to(HERE) else str(folder)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--new", type=Path, nargs="+", default=[HERE / "eval_all"])
    parser.add_argument("--out", type=Path, default=HERE / "ema_comparison.md")
    parser.add_argument("--about", default="", help="a line on where the --new tables came from")
    args = parser.parse_args()
    old_folders = [HERE / f for fs in OLD.values() for f in fs]
    new, old = log_mse(args.new), log_mse(old_folders)
    sources = ", ".join(f"`{shown(f)}/`" for f in args.new)
    text = ["# What dropping the EMA changed", "",
            f"Made by `python docs/results/ema_comparison.py` from the CSV tables of {sources} "
            "against the committed `robotasks9_pose/`, `robotasks9_pose_pouring_scoop/`, "
            "`robotasks9_joint/` (RoboTasks9 smoothed, EMA γ = 0.2) and `generated/`. Rankings "
            "by the mean log10 test MSE over seeds 0-2, best first; in bold the maps whose place "
            "changed.", *([f"\n{args.about}"] if args.about else []), "",
            *regression_section(new, old), *lipschitz_section(lipschitz(args.new), lipschitz(old_folders)),
            *linearization_section(args.new, old_folders)]
    args.out.write_text("\n".join(text))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
