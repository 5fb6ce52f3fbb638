"""Figures of the chapter-5 analysis (matplotlib, imported here only, with the Agg backend).

- :func:`phase_figure`: a trial's hand speed with its phase boundaries (solid) and movement
  onset and offset (dotted), the height on a second axis; or a grid of trials.
- :func:`criteria_figure`: the mean normalised criteria over the participants, phase after
  phase (each time-normalised to 0-100 %), with the regions where each phase's dominant
  criterion is significantly higher than the others shaded (Figures 5.1, 5.3, 5.5, 5.7).
- :func:`spm_figure`: two criteria, their mean +- st.d. (top) and SPM{t} of their difference
  with the critical thresholds and the significant clusters shaded (bottom) (Figures 5.2, 5.4,
  5.6, 5.8).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from rhubm_qp.evaluate.report.figures import _pyplot

if TYPE_CHECKING:
    from rhubm_qp.evaluate.analysis.dominance_results import PhaseDominance
    from rhubm_qp.evaluate.analysis.trial_phases import PhaseTrial

CRITERION_COLORS = {
    "LM": "#1b9e77",
    "AM": "#d95f02",
    "LVR": "#7570b3",
    "AVR": "#e7298a",
    "LMA": "#66a61e",
    "AMA": "#e6ab02",
    "GL": "#666666",
}


def _draw_phases(ax: Any, trial: PhaseTrial, legend: bool) -> None:
    """One trial; phase names and the legend only on a single (large) figure."""
    seg = trial.segmentation
    t = trial.time - trial.time[0]
    ax.plot(t, trial.speed, color="black", lw=1.2, label="palm speed")
    twin = ax.twinx()
    twin.plot(t, trial.height, color="tab:blue", lw=0.9, alpha=0.8, label="height")
    if legend:  # the grid says it once, in its title
        ax.set_ylabel("speed [m/s]")
        twin.set_ylabel("height above start [m]", color="tab:blue")
    if seg is None:
        return
    color = "tab:orange" if seg.fallback else "tab:red"
    for b in seg.boundaries:
        ax.axvline(t[b], color=color, lw=1.3)
    for b in (seg.onset, seg.offset):
        ax.axvline(t[b], color=color, lw=1.0, ls=":")
    edges = [seg.onset, *seg.boundaries, seg.offset]
    top = float(np.max(trial.speed)) if trial.speed.size else 1.0
    if legend:
        for name, a, b in zip(seg.phases, edges[:-1], edges[1:], strict=True):
            ax.text(0.5 * (t[a] + t[b]), 1.02 * top, name, ha="center", va="bottom", fontsize=7)
    ax.set_ylim(0.0, 1.15 * top)
    note = f" FALLBACK: {seg.reason}" if seg.fallback else ""
    ax.set_title(f"{trial.participant} {trial.task} #{trial.number}{note}", fontsize=8)
    if legend:
        lines = ax.get_lines()[:1] + twin.get_lines()[:1]
        ax.legend(lines, [str(x.get_label()) for x in lines], loc="upper right", fontsize=7)


def phase_figure(trials: Sequence[PhaseTrial], path: Path, columns: int = 4) -> Path:
    """One trial (a large figure) or a grid of trials, each with its phases drawn."""
    plt = _pyplot()
    n = len(trials)
    if n == 1:
        fig, ax = plt.subplots(figsize=(9, 4), constrained_layout=True)
        _draw_phases(ax, trials[0], legend=True)
        ax.set_xlabel("time [s]")
    else:
        rows = -(-n // columns)
        fig, axes = plt.subplots(rows, columns, figsize=(4.2 * columns, 2.6 * rows))
        fig.subplots_adjust(left=0.04, right=0.95, bottom=0.04, top=0.93, wspace=0.4, hspace=0.45)
        for ax, trial in zip(np.ravel(axes), trials, strict=False):
            _draw_phases(ax, trial, legend=False)
        names = ", ".join(trials[0].segmentation.phases) if trials[0].segmentation else ""
        fig.suptitle(
            f"{trials[0].task}: palm speed [m/s] (black, left), height above the start [m] "
            f"(blue, right), phase boundaries (red; orange: fallback), movement onset and "
            f"offset (dotted); phases: {names}",
            fontsize=10,
        )
        for ax in np.ravel(axes)[n:]:
            ax.set_visible(False)
    fig.savefig(path, dpi=90 if n == 1 else 70)
    plt.close(fig)
    return path


def _phase_axis(result: PhaseDominance) -> tuple[Any, int]:
    n_points = next(iter(result.curves.values())).shape[2]
    return np.linspace(0.0, 100.0, n_points), n_points


def _decorate_phases(ax: Any, result: PhaseDominance) -> None:
    for p, name in enumerate(result.phases):
        if p:
            ax.axvline(100.0 * p, color="0.3", lw=0.8)
        ax.text(
            100.0 * p + 50.0,
            1.0,
            name,
            transform=ax.get_xaxis_transform(),
            ha="center",
            va="bottom",
            fontsize=8,
        )
    ax.set_xlim(0.0, 100.0 * len(result.phases))
    ax.set_xlabel("phase after phase, each 0-100 % [%]")


def criteria_figure(result: PhaseDominance, task: str, path: Path) -> Path:
    """Mean normalised criteria with each phase's dominant criterion's regions shaded."""
    plt = _pyplot()
    x, _ = _phase_axis(result)
    fig, ax = plt.subplots(figsize=(3.0 * len(result.phases) + 2.0, 4.5), constrained_layout=True)
    for name in result.criteria:
        mean = result.mean(name)
        color = CRITERION_COLORS.get(name)
        for p in range(len(result.phases)):
            ax.plot(100.0 * p + x, mean[p], color=color, lw=1.6, label=name if p == 0 else None)
    for p, summary in enumerate(result.summaries):
        if summary.dominant is None:
            continue
        color = CRITERION_COLORS.get(summary.dominant, "0.5")
        higher = [
            (c.start, c.end)
            for comparison in result.comparisons
            if comparison.phase == summary.phase
            for c in comparison.significant
            if c.higher == summary.dominant
        ]
        for a, b in higher:  # above at least one other: light
            ax.axvspan(100.0 * p + a, 100.0 * p + b, color=color, alpha=0.08, lw=0)
        for a, b in summary.regions[summary.dominant]:  # above all others: darker
            ax.axvspan(100.0 * p + a, 100.0 * p + b, color=color, alpha=0.25, lw=0)
    _decorate_phases(ax, result)
    ax.set_ylabel("normalised criterion (mean over participants)")
    ax.set_ylim(-0.02, 1.02)
    dominant = ", ".join(f"{s.phase}: {s.dominant or 'none'}" for s in result.summaries)
    fig.suptitle(
        f"{task}: mean normalised criteria ({len(result.subjects)} participants); shaded: the "
        f"dominant criterion significantly higher than another (light) / all others (dark)\n"
        f"dominant: {dominant}",
        fontsize=9,
    )
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8)
    ax.grid(alpha=0.3)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def spm_figure(result: PhaseDominance, task: str, pair: tuple[str, str], path: Path) -> Path:
    """Two criteria: mean +- st.d. (top), SPM{t} with thresholds and clusters (bottom)."""
    plt = _pyplot()
    a, b = pair
    x, _ = _phase_axis(result)
    fig, (left, right) = plt.subplots(
        2, 1, figsize=(2.2 * len(result.phases) + 2.0, 7.0), sharex=True, constrained_layout=True
    )
    for name in pair:
        mean, std = result.mean(name), result.std(name)
        color = CRITERION_COLORS.get(name)
        for p in range(len(result.phases)):
            xs = 100.0 * p + x
            left.plot(xs, mean[p], color=color, lw=1.6, label=name if p == 0 else None)
            left.fill_between(xs, mean[p] - std[p], mean[p] + std[p], color=color, alpha=0.2)
    left.set_ylabel("normalised criterion")
    left.legend(loc="upper right", fontsize=8)
    for p, phase in enumerate(result.phases):
        comparison = result.comparison(phase, a, b)
        sign = 1.0 if comparison.a == a else -1.0  # plot t of a - b
        xs = 100.0 * p + x
        right.plot(xs, sign * comparison.t, color="black", lw=1.3)
        if np.isfinite(comparison.threshold):
            for level in (comparison.threshold, -comparison.threshold):
                right.plot(xs, np.full_like(xs, level), color="tab:red", ls="--", lw=0.8)
        for c in comparison.significant:
            ax_color = CRITERION_COLORS.get(c.higher, "0.5")
            right.axvspan(100.0 * p + c.start, 100.0 * p + c.end, color=ax_color, alpha=0.3)
    right.axhline(0.0, color="0.5", lw=0.6)
    right.set_ylabel(f"SPM{{t}} of {a} - {b}")
    for ax in (left, right):
        _decorate_phases(ax, result)
        ax.grid(alpha=0.3)
    left.set_xlabel("")
    fig.suptitle(
        f"{task}: {a} and {b} (mean +- st.d. over {len(result.subjects)} participants); "
        f"SPM paired t-test, alpha {result.alpha:g}, clusters shaded in the higher one's colour",
        fontsize=9,
    )
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


__all__ = ["criteria_figure", "phase_figure", "spm_figure"]
