"""Which criterion dominates which phase of a task: SPM paired t-tests over subjects (ch. 5).

The steps, as chapter 5 and section 3.6 describe them:

1. **Criterion series.** Each criterion along each trial (:func:`criterion_series` computes them
   from measured joint angles, with the hand's direction of motion from finite differences).
2. **Normalisation to 0..1**, per trial and per criterion, min-max over the *whole* trial:
   ``(f - min f) / (max f - min f)``, so a phase keeps its level relative to the rest of the
   trial (a criterion low throughout a phase stays low there). A criterion constant over a
   trial (``max = min``, e.g. LVR of a hand that never moves) normalises to 0 throughout.
   ``normalisation="none"`` takes the values as given. ``orientation="goal"`` then flips the
   minimised criteria (GL) to ``1 - f``, so "higher" means "better by its goal"; the default
   ``"value"`` compares the normalised values themselves, as Figures 5.1-5.8 plot them.
3. **Phases and time normalisation.** Each trial is split at its phase boundaries and each
   phase resampled to ``n_points`` (101: 0..100 % of the phase) by linear interpolation.
   Boundaries are frames of the trial, and adjacent phases share their boundary sample.
4. **Subjects.** Trials of one subject are averaged (after steps 2-3): one curve per subject.
5. **SPM.** For each phase and each pair ``(a, b)`` of criteria a paired t-test over the
   subjects, ``spm1d.stats.ttest_paired(a, b).inference(alpha, two_tailed=True)`` (through the
   adapter :mod:`rhubm_qp.evaluate.analysis._spm`): the clusters where ``a`` or ``b`` is
   significantly higher, with their start and end [% of the phase] and p-values. ``alpha`` is per
   test: no correction across pairs or phases (pass e.g. ``alpha / n_tests`` for Bonferroni).
6. **Dominant criterion per phase.** A criterion's score in a phase is, with
   ``rule="all_others"`` (default), the fraction of the phase in which it is significantly
   higher than *every* criterion it is compared with (the intersection of its significant
   clusters over its partners); with ``rule="mean_pairwise"``, the mean over its partners of
   the fraction in which it is significantly higher. The dominant criterion has the largest
   score. If the largest score is 0 there is none (``dominant = None``, ``tied = ()``); if
   several criteria share it (within 1e-9) there is none either and ``tied`` names them.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any

import numpy as np

from rhubm_qp.evaluate.analysis._intervals import Interval, intersect, length, union
from rhubm_qp.evaluate.analysis.dominance_results import (
    Cluster,
    PairComparison,
    PhaseDominance,
    PhaseSummary,
    Rule,
)
from rhubm_qp.evaluate.analysis.normalisation import (
    N_POINTS,
    Array,
    Normalisation,
    Orientation,
    normalise_minmax,
    phase_curves,
    phase_edges,
    prepare_series,
    time_normalise,
)
from rhubm_qp.evaluate.analysis.series import CriterionSeries, criterion_series
from rhubm_qp.exceptions import CriterionError, ScheduleError

_TIE = 1e-9


def phase_dominance(
    trials: Sequence[CriterionSeries | Mapping[str, Any]],
    phases: Any,
    *,
    subjects: Sequence[Any] | None = None,
    criteria: Sequence[str] | None = None,
    pairs: Sequence[tuple[str, str]] | None = None,
    phase_names: Sequence[str] | None = None,
    alpha: float = 0.05,
    n_points: int = N_POINTS,
    normalisation: Normalisation = "trial",
    orientation: Orientation = "value",
    rule: Rule = "all_others",
) -> PhaseDominance:
    """Compare criteria phase by phase with SPM paired t-tests over subjects (chapter 5).

    Args:
        trials: Per trial, criterion name -> values per frame (N,), or a
            :class:`CriterionSeries`.
        phases: The phase boundaries: a :class:`~rhubm_qp.ik.phases.Schedule` (its phases on each
            trial's frames), a 1-D sequence of fractions ``[0, ..., 1]`` (boundary at frame
            ``fraction * (N - 1)``, shared by the trials), or one sequence per trial of boundary
            frames ``[0, ..., N - 1]`` (integers).
        subjects: Subject of each trial (default: each trial its own subject).
        criteria: Criteria to use (default: those every trial has, in the first trial's order).
        pairs: Pairs to compare (default: every pair of ``criteria``).
        phase_names: Names of the phases (default: the schedule's, else P1, P2, ...).
        alpha: Per-test alpha, 0 < alpha < 1.
        n_points: Points per time-normalised phase (>= 2).
        normalisation: ``"trial"`` (min-max per trial) or ``"none"``.
        orientation: ``"value"`` or ``"goal"`` (minimised criteria flipped to ``1 - f``).
        rule: ``"all_others"`` or ``"mean_pairwise"`` (module docstring, step 6).

    Raises:
        CriterionError: Missing or non-finite criterion values, bad pairs, subjects or alpha.
        ScheduleError: Phase boundaries that do not fit a trial, or bad ``n_points``.
    """
    series = [t.values if isinstance(t, CriterionSeries) else t for t in trials]
    if not series:
        raise CriterionError("trials: expected at least one trial")
    names = (
        tuple(criteria)
        if criteria is not None
        else tuple(n for n in series[0] if all(n in s for s in series))
    )
    pair_list = _pairs(names, pairs)
    _check_options(alpha, n_points, normalisation, orientation, rule)
    labels = [str(s) for s in (subjects if subjects is not None else range(1, len(series) + 1))]
    if len(labels) != len(series):
        raise CriterionError(f"subjects: expected {len(series)} labels, got {len(labels)}")
    order = tuple(dict.fromkeys(labels))
    if len(order) < 2:
        raise CriterionError("subjects: a paired t-test over subjects needs at least 2 subjects")
    per_trial, default_names = [], None
    for i, values in enumerate(series):
        arrays = _trial_values(values, names, i)
        edges, default_names = phase_edges(phases, len(arrays[names[0]]), i, len(series))
        per_trial.append(
            {
                n: phase_curves(prepare_series(n, f, normalisation, orientation), edges, n_points)
                for n, f in arrays.items()
            }
        )
    counts = {c[names[0]].shape[0] for c in per_trial}
    if len(counts) != 1:
        raise ScheduleError(f"phases: the trials have different numbers of phases {counts}")
    n_phases = counts.pop()
    phase_labels = tuple(phase_names or default_names or [f"P{k + 1}" for k in range(n_phases)])
    if len(phase_labels) != n_phases:
        raise ScheduleError(f"phase_names: expected {n_phases} names, got {list(phase_labels)}")
    curves = {  # one curve per subject: the mean of the subject's trials
        n: np.stack(
            [
                np.mean([c[n] for c, s in zip(per_trial, labels, strict=True) if s == who], axis=0)
                for who in order
            ]
        )
        for n in names
    }
    comparisons = _compare(curves, phase_labels, pair_list, float(alpha))
    summaries = tuple(
        _summary(phase, names, [c for c in comparisons if c.phase == phase], rule)
        for phase in phase_labels
    )
    return PhaseDominance(
        names,
        phase_labels,
        order,
        MappingProxyType(curves),
        comparisons,
        summaries,
        float(alpha),
        rule,
    )


def _check_options(
    alpha: float, n_points: int, normalisation: Any, orientation: Any, rule: Any
) -> None:
    if not 0.0 < float(alpha) < 1.0:
        raise CriterionError(f"alpha: expected 0 < alpha < 1, got {alpha!r}")
    if isinstance(n_points, bool) or not isinstance(n_points, int | np.integer) or n_points < 2:
        raise ScheduleError(f"n_points: expected an integer >= 2, got {n_points!r}")
    for value, field, valid in (
        (normalisation, "normalisation", ("trial", "none")),
        (orientation, "orientation", ("value", "goal")),
        (rule, "rule", ("all_others", "mean_pairwise")),
    ):
        if value not in valid:
            raise CriterionError(f"{field}: expected one of {list(valid)}, got {value!r}")


def _compare(
    curves: Mapping[str, Array],
    phases: tuple[str, ...],
    pairs: list[tuple[str, str]],
    alpha: float,
) -> tuple[PairComparison, ...]:
    """The SPM paired t-test of every pair in every phase."""
    from rhubm_qp.evaluate.analysis import _spm  # spm1d only when a test is run

    out = []
    for p, phase in enumerate(phases):
        for a, b in pairs:
            result = _spm.paired_ttest(curves[a][:, p], curves[b][:, p], alpha)
            pct = 100.0 / (result.t.size - 1)  # node -> % of the phase
            clusters = tuple(
                Cluster(
                    a if c.sign > 0 else b, b if c.sign > 0 else a, c.start * pct, c.end * pct, c.p
                )
                for c in result.clusters
            )
            out.append(
                PairComparison(
                    phase, a, b, result.t, result.threshold, clusters, result.tested, alpha
                )
            )
    return tuple(out)


def _pairs(
    names: tuple[str, ...], pairs: Sequence[tuple[str, str]] | None
) -> list[tuple[str, str]]:
    if len(names) < 2:
        raise CriterionError(f"criteria: expected at least 2 to compare, got {list(names)}")
    if pairs is None:
        return list(itertools.combinations(names, 2))
    out = [(str(a), str(b)) for a, b in pairs]
    for a, b in out:
        if a == b or a not in names or b not in names:
            raise CriterionError(
                f"pairs: ({a!r}, {b!r}) is not a pair of two different criteria of {list(names)}"
            )
    return out


def _trial_values(values: Mapping[str, Any], names: tuple[str, ...], i: int) -> dict[str, Array]:
    missing = [n for n in names if n not in values]
    if missing:
        raise CriterionError(f"trial {i}: no values for {missing}; it has {list(values)}")
    arrays = {n: np.asarray(values[n], dtype=float) for n in names}
    lengths = {a.shape for a in arrays.values()}
    if len(lengths) != 1 or len(next(iter(lengths))) != 1:
        raise CriterionError(f"trial {i}: expected one (N,) series per criterion, got {lengths}")
    for n, a in arrays.items():
        if not np.all(np.isfinite(a)):
            raise CriterionError(f"trial {i}: non-finite values of {n}")
    return arrays


def _summary(
    phase: str, names: tuple[str, ...], comparisons: list[PairComparison], rule: Rule
) -> PhaseSummary:
    """Step 6 of the module docstring for one phase."""
    regions: dict[str, tuple[Interval, ...]] = {}
    scores: dict[str, float] = {}
    for name in names:
        mine = [c for c in comparisons if name in (c.a, c.b)]
        if not mine:
            regions[name], scores[name] = (), 0.0
            continue
        common = union(mine[0].regions(name))
        for c in mine[1:]:
            common = intersect(common, union(c.regions(name)))
        regions[name] = tuple(common)
        if rule == "all_others":
            scores[name] = length(common) / 100.0
        else:
            scores[name] = float(np.mean([c.fraction_higher(name) for c in mine]))
    best = max(scores.values())
    top = tuple(n for n in names if best - scores[n] <= _TIE)
    if best <= _TIE:
        return PhaseSummary(
            phase, None, 0.0, MappingProxyType(scores), (), MappingProxyType(regions)
        )
    dominant = top[0] if len(top) == 1 else None
    tied = top if len(top) > 1 else ()
    return PhaseSummary(
        phase, dominant, best, MappingProxyType(scores), tied, MappingProxyType(regions)
    )


__all__ = [
    "N_POINTS",
    "Cluster",
    "CriterionSeries",
    "PairComparison",
    "PhaseDominance",
    "PhaseSummary",
    "criterion_series",
    "normalise_minmax",
    "phase_dominance",
    "time_normalise",
]
