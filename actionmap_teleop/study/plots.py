"""The study's figures (PNG, matplotlib's Agg backend, no display needed)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from actionmap_teleop.study.stats import mean_ci, wilson_interval  # noqa: E402

_COLOURS = plt.get_cmap("tab10").colors


def display_name(interface: str) -> str:
    return interface.replace("_", " ") if interface == "mode_switching" else interface.upper()


def _finite(values: Sequence[float]) -> np.ndarray:
    v = np.asarray(values, dtype=float)
    return v[np.isfinite(v)]


def _violins(ax, groups: Sequence[np.ndarray], colours, rng: np.random.Generator) -> None:
    for x, (v, colour) in enumerate(zip(groups, colours, strict=True), start=1):
        if v.size >= 2 and np.ptp(v) > 0:  # a KDE needs spread; otherwise only the points
            body = ax.violinplot([v], positions=[x], widths=0.8, showextrema=False)["bodies"][0]
            body.set_facecolor(colour)
            body.set_alpha(0.35)
        if v.size:
            ax.scatter(x + rng.uniform(-0.12, 0.12, v.size), v, s=10, color=colour, zorder=3)
            ax.hlines(np.median(v), x - 0.3, x + 0.3, color="black", lw=2, zorder=4)


def tlx_ylabel(key: str) -> str:
    """The y label of a NASA-TLX panel: what 0 and 100 mean on that scale (questionnaire.py)."""
    if key == "performance":
        return "score (0 = perfect, 100 = failure)"
    if key == "raw":
        return "mean of the 6 scales (lower is better)"
    return "score (0 = very low, 100 = very high)"


def tlx_violins(
    values: Mapping[str, Mapping[str, Sequence[float]]],
    scales: Sequence[tuple[str, str]],
    path: str | Path,
) -> Path:
    """One violin panel per NASA-TLX scale (key, title; "raw" = raw TLX): medians as bars.

    Every panel has its own y label: "performance" runs from 0 = perfect to 100 = failure,
    the other scales from 0 = very low to 100 = very high (lower is better on all).
    """
    interfaces = list(values)
    cols = 4
    rows = int(np.ceil(len(scales) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.4 * cols, 3.1 * rows), squeeze=False, sharey=True)
    rng = np.random.default_rng(0)  # jitter only
    colours = [_COLOURS[k % 10] for k in range(len(interfaces))]
    for ax, (key, title) in zip(axes.flat, scales, strict=False):
        _violins(ax, [_finite(values[i].get(key, [])) for i in interfaces], colours, rng)
        ax.set_title(title, fontsize=10)
        ax.set_xticks(
            range(1, len(interfaces) + 1), [display_name(i) for i in interfaces], fontsize=8, rotation=20
        )
        ax.set_ylim(-5, 105)
        ax.set_ylabel(tlx_ylabel(key), fontsize=8)
        ax.tick_params(axis="y", labelleft=True)  # sharey hides them off the first column
        ax.grid(axis="y", alpha=0.3)
    for ax in list(axes.flat)[len(scales) :]:
        ax.axis("off")
    fig.suptitle("NASA-TLX per interface (one point per participant; lower is better; bars: medians)")
    fig.tight_layout()
    return _save(fig, path)


def likert_bars(
    values: Mapping[str, Mapping[str, Sequence[float]]],
    items: Sequence[tuple[str, str]],
    path: str | Path,
    levels: int = 7,
) -> Path:
    """Stacked shares of the answers 1..levels, one panel per item, one bar per interface."""
    interfaces = list(values)
    fig, axes = plt.subplots(
        len(items), 1, figsize=(8.0, 1.0 + 0.45 * len(interfaces) * len(items)), squeeze=False, sharex=True
    )
    cmap = plt.get_cmap("RdYlGn")
    level_colours = [cmap(k / (levels - 1)) for k in range(levels)]
    y = np.arange(len(interfaces))
    for ax, (key, statement) in zip(axes[:, 0], items, strict=True):
        left = np.zeros(len(interfaces))
        shares = []
        for i in interfaces:
            v = _finite(values[i].get(key, []))
            counts = np.array([(v == level).sum() for level in range(1, levels + 1)], dtype=float)
            shares.append(counts / counts.sum() * 100 if counts.sum() else counts)
        shares = np.array(shares)
        for level in range(levels):
            ax.barh(
                y,
                shares[:, level],
                left=left,
                color=level_colours[level],
                edgecolor="white",
                label=str(level + 1),
            )
            left += shares[:, level]
        for yi, i in zip(y, interfaces, strict=True):
            v = _finite(values[i].get(key, []))
            if v.size:
                ax.text(101, yi, f"median {np.median(v):g}", va="center", fontsize=8)
        ax.set_yticks(y, [display_name(i) for i in interfaces], fontsize=8)
        ax.invert_yaxis()
        ax.set_title(f"{key}: {statement}", fontsize=9, loc="left")
        ax.set_xlim(0, 118)
    axes[-1, 0].set_xlabel("share of answers (%)")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(
        handles,
        labels,
        title="1 = strongly disagree, 7 = strongly agree",
        ncol=levels,
        loc="lower center",
        fontsize=8,
        title_fontsize=8,
        bbox_to_anchor=(0.5, 0.0),
    )
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    return _save(fig, path)


def success_bars(
    counts: Mapping[str, Mapping[str, tuple[int, int]]],
    measures: Sequence[tuple[str, str]],
    path: str | Path,
    title: str = "success rate per interface",
) -> Path:
    """Grouped bars of success rates (measure key, label) with 95 % Wilson intervals."""
    interfaces = list(counts)
    width = 0.8 / max(len(interfaces), 1)
    x = np.arange(len(measures))
    fig, ax = plt.subplots(figsize=(1.6 + 1.5 * len(measures), 3.8))
    for k, i in enumerate(interfaces):
        rates, lo, hi = [], [], []
        for key, _ in measures:
            s, n = counts[i].get(key, (0, 0))
            rate = s / n if n else np.nan
            a, b = wilson_interval(s, n)
            rates.append(rate)
            lo.append(max(rate - a, 0.0) if n else 0.0)  # rounding may put rate outside
            hi.append(max(b - rate, 0.0) if n else 0.0)
        ax.bar(
            x + (k - (len(interfaces) - 1) / 2) * width,
            rates,
            width,
            yerr=[lo, hi],
            capsize=3,
            color=_COLOURS[k % 10],
            label=display_name(i),
        )
    ax.set_xticks(x, [label for _, label in measures])
    ax.set_ylim(0, 1.2)  # headroom for the legend above the bars
    ax.set_yticks(np.linspace(0, 1, 6))
    ax.set_ylabel("rate (95 % Wilson interval)")
    ax.set_title(title)
    ax.legend(fontsize=8, ncol=max(len(interfaces), 1), loc="upper center")
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    return _save(fig, path)


def participant_success_bars(
    rates: Mapping[str, Mapping[str, Sequence[float]]],
    measures: Sequence[tuple[str, str]],
    path: str | Path,
    title: str = "success rate per interface",
) -> Path:
    """Mean of per-participant rates (interface -> measure -> one rate per participant).

    Error bars: 95 % t-interval over participants (stats.mean_ci); dots: the participants.
    """
    interfaces = list(rates)
    width = 0.8 / max(len(interfaces), 1)
    x = np.arange(len(measures))
    fig, ax = plt.subplots(figsize=(1.6 + 1.5 * len(measures), 4.0))
    rng = np.random.default_rng(0)  # jitter only
    for k, i in enumerate(interfaces):
        pos = x + (k - (len(interfaces) - 1) / 2) * width
        means, lo, hi = [], [], []
        for xi, (key, _) in zip(pos, measures, strict=True):
            v = _finite(rates[i].get(key, []))
            m, a, b = mean_ci(v)
            means.append(m)
            lo.append(max(m - a, 0.0) if np.isfinite(a) else 0.0)
            hi.append(max(b - m, 0.0) if np.isfinite(b) else 0.0)
            if v.size:
                ax.scatter(
                    xi + rng.uniform(-0.25, 0.25, v.size) * width, v, s=6, color="black", alpha=0.5, zorder=4
                )
        ax.bar(
            pos,
            means,
            width,
            yerr=[lo, hi],
            capsize=3,
            color=_COLOURS[k % 10],
            label=display_name(i),
            alpha=0.85,
        )
    ax.set_xticks(x, [label for _, label in measures])
    ax.set_ylim(-0.03, 1.05)
    ax.set_yticks(np.linspace(0, 1, 6))
    ax.set_ylabel("mean per-participant rate\n(95 % t-interval over participants)", fontsize=9)
    ax.set_title(title + "\n(dots: participants)", fontsize=10, pad=24)
    ax.legend(
        fontsize=8, ncol=max(len(interfaces), 1), loc="lower center", bbox_to_anchor=(0.5, 1.0), frameon=False
    )
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    return _save(fig, path)


def _save(fig, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
