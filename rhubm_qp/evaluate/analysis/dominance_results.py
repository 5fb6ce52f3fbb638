"""Results of :func:`~rhubm_qp.evaluate.analysis.phase_dominance`: SPM clusters, pair comparisons,
and the dominant criterion per phase (chapter 5, steps 5-6)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.evaluate.analysis._intervals import Interval, length, union

Array = NDArray[np.float64]
Rule = Literal["all_others", "mean_pairwise"]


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
            (zero variance of the difference; see :mod:`rhubm_qp.evaluate.analysis._spm`).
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
        return length(union(self.regions(name))) / 100.0


@dataclass(frozen=True)
class PhaseSummary:
    """The dominant criterion of a phase (:mod:`~rhubm_qp.evaluate.analysis.phase_dominance`, step
    6).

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


__all__ = ["Cluster", "PairComparison", "PhaseDominance", "PhaseSummary", "Rule"]
