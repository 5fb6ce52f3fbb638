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
   adapter :mod:`rhubm_qp.analysis._spm`): the clusters where ``a`` or ``b`` is significantly
   higher, with their start and end [% of the phase] and p-values. ``alpha`` is per test: no
   correction across pairs or phases (pass e.g. ``alpha / n_tests`` for Bonferroni).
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
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import NDArray

from rhubm_qp._validation import as_configuration
from rhubm_qp.criteria import CRITERIA, Criterion, CriterionContext, get_criterion
from rhubm_qp.exceptions import CriterionError, ScheduleError
from rhubm_qp.rotations import log_so3

if TYPE_CHECKING:
    from rhubm_qp.model import UpperBodyModel

Array = NDArray[np.float64]
Normalisation = Literal["trial", "none"]
Orientation = Literal["value", "goal"]
Rule = Literal["all_others", "mean_pairwise"]
Interval = tuple[float, float]

#: Points per time-normalised phase (0, 1, ..., 100 % of the phase).
N_POINTS = 101
_TIE = 1e-9


# ---------------------------------------------------------------- building blocks
def normalise_minmax(values: Any) -> Array:
    """``(f - min f) / (max f - min f)`` of a series (N,); a constant series gives zeros."""
    f = np.asarray(values, dtype=float)
    low, span = float(np.min(f)), float(np.ptp(f))
    return (f - low) / span if span > 0.0 else np.zeros_like(f)


def time_normalise(
    values: Any, n_points: int = N_POINTS, start: float = 0.0, end: float | None = None
) -> Array:
    """Resample samples ``values`` (N,) at ``n_points`` equally spaced times from ``start`` to
    ``end`` [frames, default the last sample] by linear interpolation, (n_points,)."""
    f = np.asarray(values, dtype=float)
    stop = f.size - 1.0 if end is None else float(end)
    return np.interp(np.linspace(float(start), stop, int(n_points)), np.arange(f.size), f)


@dataclass(frozen=True)
class CriterionSeries:
    """Criteria along one trial (:func:`criterion_series`).

    Attributes:
        values: Criterion name -> value per frame, (N,).
        linear_velocity: Palm-centre velocity [m/s] (m/frame without a rate), (N, 3).
        angular_velocity: Hand angular velocity, base frame [rad/s] (rad/frame), (N, 3).
        rate: Frame rate [Hz] or None.
        payload: Mass in the hand [kg].
    """

    values: Mapping[str, Array]
    linear_velocity: Array
    angular_velocity: Array
    rate: float | None
    payload: float


def criterion_series(
    model: UpperBodyModel,
    q: Any,
    criteria: Iterable[str | Criterion] = tuple(CRITERIA),
    *,
    payload: float | str = 0.0,
    rate: float | None = None,
    weights: Any = None,
    still_speed: tuple[float, float] = (0.0, 0.0),
) -> CriterionSeries:
    """The criteria along a trajectory ``q`` (N, 10) [rad], with its direction of motion.

    The direction of each frame is the hand's velocity by finite differences: the palm centre's
    (``numpy.gradient``: central, one-sided at the ends) for LVR/LMA, and the base-frame angular
    velocity ``log(R_{i+1} R_{i-1}^T) / 2`` (one-sided at the ends) for AVR/AMA. A frame whose
    speed is at most ``still_speed`` (linear, angular) has no direction; the criteria define
    that case (LVR, AVR, LMA, AMA give 0). One frame has no motion at all.

    Args:
        payload: Mass in the hand [kg] or a Table 3.3 object name (GL).
        rate: Frame rate [Hz]: velocities per second (else per frame).
        weights: Joint weights (10,) for the velocity ratio / mechanical advantage (None: the
            model's link weights).
        still_speed: Speeds [m/s, rad/s] (per frame without ``rate``) counted as still.
    """
    arr, _ = as_configuration(q)
    if isinstance(payload, str):
        payload = CriterionContext.for_payload(payload).payload
    if rate is not None and not float(rate) > 0.0:
        raise CriterionError(f"rate: expected a frame rate > 0 Hz, got {rate!r}")
    hand = model.hand_pose(arr)
    linear: Array = np.zeros((len(arr), 3))
    angular: Array = np.zeros((len(arr), 3))
    if len(arr) > 1:
        linear = np.gradient(hand[:, :3, 3], axis=0)
        rot = hand[:, :3, :3]
        later = np.concatenate([rot[1:2], rot[2:], rot[-1:]])
        earlier = np.concatenate([rot[:1], rot[:-2], rot[-2:-1]])
        angular = log_so3(later @ np.swapaxes(earlier, 1, 2))
        angular[1:-1] /= 2.0
    scale = 1.0 if rate is None else float(rate)
    linear, angular = linear * scale, angular * scale
    for velocity, limit in zip((linear, angular), still_speed, strict=True):
        velocity[np.linalg.norm(velocity, axis=1) <= float(limit)] = 0.0
    context = CriterionContext(
        direction=np.hstack([linear, angular]), weights=weights, payload=float(payload)
    )
    values = {
        c.name: np.asarray(c.value(model, arr, context), float)
        for c in map(get_criterion, criteria)
    }
    return CriterionSeries(
        MappingProxyType(values),
        linear,
        angular,
        None if rate is None else float(rate),
        float(payload),
    )


# ------------------------------------------------------------------------ results
@dataclass(frozen=True)
class Cluster:
    """Where ``higher`` is significantly above ``lower``: ``start .. end`` [% of the phase]."""

    higher: str
    lower: str
    start: float
    end: float
    p: float


@dataclass(frozen=True)
class PairComparison:
    """The SPM paired t-test of criteria ``a`` and ``b`` in one phase.

    Attributes:
        phase: Phase name.
        a, b: The criteria; ``t`` is SPM{t} of ``a - b`` (n_points,), NaN at untested nodes
            (zero variance of the difference; see :mod:`rhubm_qp.analysis._spm`).
        threshold: Critical |t| at ``alpha`` (NaN if nothing could be tested).
        clusters: Supra-threshold clusters, each with its p-value.
        tested: Nodes that were tested, (n_points,).
        alpha: The test's alpha.
    """

    phase: str
    a: str
    b: str
    t: Array
    threshold: float
    clusters: tuple[Cluster, ...]
    tested: NDArray[np.bool_]
    alpha: float

    @property
    def significant(self) -> tuple[Cluster, ...]:
        """The clusters with ``p <= alpha``."""
        return tuple(c for c in self.clusters if c.p <= self.alpha)

    def regions(self, name: str) -> tuple[Interval, ...]:
        """Intervals [% of the phase] where ``name`` is significantly higher than the other."""
        return tuple((c.start, c.end) for c in self.significant if c.higher == name)

    def fraction_higher(self, name: str) -> float:
        """Fraction (0..1) of the phase where ``name`` is significantly higher."""
        return _length(_union(self.regions(name))) / 100.0


@dataclass(frozen=True)
class PhaseSummary:
    """The dominant criterion of a phase (module docstring, step 6).

    Attributes:
        phase: Phase name.
        dominant: The criterion with the largest score, or None (no significance, or a tie).
        score: The dominant criterion's (or the tied ones') score, fraction 0..1 of the phase.
        scores: Every criterion's score.
        tied: The criteria sharing the largest score when there is a tie, else ().
        regions: Per criterion, the intervals [% of the phase] where it is significantly higher
            than every criterion it is compared with.
    """

    phase: str
    dominant: str | None
    score: float
    scores: Mapping[str, float]
    tied: tuple[str, ...]
    regions: Mapping[str, tuple[Interval, ...]]


@dataclass(frozen=True)
class PhaseDominance:
    """Result of :func:`phase_dominance`.

    Attributes:
        criteria: Criterion names compared.
        phases: Phase names.
        subjects: Subject labels, in the order of the curves' first axis.
        curves: Criterion -> normalised, time-normalised curves (subjects, phases, n_points).
        comparisons: One per phase and pair.
        summaries: One per phase.
        alpha: Per-test alpha.
        rule: The dominance rule.
    """

    criteria: tuple[str, ...]
    phases: tuple[str, ...]
    subjects: tuple[str, ...]
    curves: Mapping[str, Array]
    comparisons: tuple[PairComparison, ...]
    summaries: tuple[PhaseSummary, ...]
    alpha: float
    rule: Rule

    @property
    def dominant(self) -> Mapping[str, str | None]:
        """Phase -> dominant criterion (or None)."""
        return MappingProxyType({s.phase: s.dominant for s in self.summaries})

    def comparison(self, phase: str, a: str, b: str) -> PairComparison:
        """The comparison of ``a`` and ``b`` in ``phase`` (either order; ``t`` is of the
        stored ``a - b``)."""
        for c in self.comparisons:
            if c.phase == phase and {c.a, c.b} == {a, b}:
                return c
        raise KeyError(f"no comparison of {a} and {b} in phase {phase!r}")

    def mean(self, name: str) -> Array:
        """Mean curve over subjects (phases, n_points)."""
        return np.asarray(self.curves[name].mean(axis=0))

    def std(self, name: str) -> Array:
        """Standard deviation over subjects (ddof 1) (phases, n_points)."""
        return np.asarray(self.curves[name].std(axis=0, ddof=1))

    def table(self) -> tuple[tuple[str, ...], ...]:
        """Rows ``(phase, dominant, % of phase, significant clusters)`` with a header row."""
        rows = [("phase", "dominant", "% of phase", "significant clusters")]
        for summary in self.summaries:
            found = [
                f"{c.higher}>{c.lower} {c.start:.0f}-{c.end:.0f}% (p={c.p:.3g})"
                for comparison in self.comparisons
                if comparison.phase == summary.phase
                for c in comparison.significant
            ]
            dominant = summary.dominant or (
                "tie: " + ", ".join(summary.tied) if summary.tied else "none"
            )
            rows.append(
                (summary.phase, dominant, f"{100 * summary.score:.0f}", "; ".join(found) or "-")
            )
        return tuple(rows)


# ------------------------------------------------------------------------ analysis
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
        phases: The phase boundaries: a :class:`~rhubm_qp.phases.Schedule` (its phases on each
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
        edges, default_names = _edges(phases, len(arrays[names[0]]), i, len(series))
        per_trial.append(
            {
                n: _curves(_prepare(n, f, normalisation, orientation), edges, n_points)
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
    from rhubm_qp.analysis import _spm  # spm1d only when a test is run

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


def _prepare(name: str, f: Array, normalisation: Normalisation, orientation: Orientation) -> Array:
    """Step 2 of the module docstring: normalised (and oriented) values of one trial."""
    out = normalise_minmax(f) if normalisation == "trial" else f
    minimised = name.upper() in CRITERIA and not CRITERIA[name.upper()].maximize
    return 1.0 - out if orientation == "goal" and minimised else out


def _edges(phases: Any, n: int, i: int, n_trials: int) -> tuple[Array, tuple[str, ...] | None]:
    """Boundary frames (P + 1,) [frames, floats] of trial ``i`` (N = ``n`` frames)."""
    if n < 2:
        raise ScheduleError(f"trial {i}: {n} frame(s); a phase needs at least 2")
    if hasattr(phases, "phase_at"):  # a rhubm_qp.phases.Schedule
        bounds = phases.phase_at(n).bounds
        edges = np.array([b[0] for b in bounds] + [n - 1], dtype=float)
        names: tuple[str, ...] | None = tuple(p.name for p in phases.phases)
    else:
        names = None
        try:
            arr = np.asarray(phases, dtype=float)
        except (TypeError, ValueError):
            raise ScheduleError(
                "phases: expected a Schedule, fractions [0, ..., 1] or per-trial frames"
            ) from None
        if arr.ndim == 1:
            if arr.size < 2 or arr[0] != 0.0 or arr[-1] != 1.0:
                raise ScheduleError(f"phases: fractions must run from 0 to 1, got {arr.tolist()}")
            edges = arr * (n - 1)
        elif arr.ndim == 2 and arr.shape[0] == n_trials:
            edges = arr[i]
            if np.any(edges != np.round(edges)) or edges[0] != 0 or edges[-1] != n - 1:
                raise ScheduleError(
                    f"phases: trial {i}: boundary frames must be integers from 0 to {n - 1} "
                    f"(the trial's last frame), got {edges.tolist()}"
                )
        else:
            raise ScheduleError(
                f"phases: expected fractions (P+1,) or one row of frames per trial "
                f"({n_trials}, P+1), got shape {arr.shape}"
            )
    if np.any(np.diff(edges) <= 0.0):
        raise ScheduleError(
            f"phases: trial {i} ({n} frames): boundaries {edges.tolist()} are not strictly "
            "increasing (a phase would be empty)"
        )
    return edges, names


def _curves(f: Array, edges: Array, n_points: int) -> Array:
    """Time-normalised phases (P, n_points) of the series ``f``."""
    return np.stack([time_normalise(f, n_points, a, b) for a, b in itertools.pairwise(edges)])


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
        common = _union(mine[0].regions(name))
        for c in mine[1:]:
            common = _intersect(common, _union(c.regions(name)))
        regions[name] = tuple(common)
        if rule == "all_others":
            scores[name] = _length(common) / 100.0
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


def _union(intervals: Iterable[Interval]) -> list[Interval]:
    out: list[Interval] = []
    for a, b in sorted(intervals):
        if out and a <= out[-1][1]:
            out[-1] = (out[-1][0], max(out[-1][1], b))
        else:
            out.append((a, b))
    return out


def _intersect(x: list[Interval], y: list[Interval]) -> list[Interval]:
    out, i, j = [], 0, 0
    while i < len(x) and j < len(y):
        a, b = max(x[i][0], y[j][0]), min(x[i][1], y[j][1])
        if b > a:
            out.append((a, b))
        if x[i][1] < y[j][1]:
            i += 1
        else:
            j += 1
    return out


def _length(intervals: Iterable[Interval]) -> float:
    return float(sum(b - a for a, b in intervals))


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
