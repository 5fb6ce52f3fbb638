"""The dissertation's two analyses of the criteria (method.md section 7).

* :func:`null_space_configurations` (chapter 4): hold the hand pose at a natural posture N, move
  the arm through the null space to either side (A, B | N | C, D, E) and tabulate LM, AM, LVR,
  AVR, LMA, AMA, GL at each configuration (Tables 4.1-4.4).
* :func:`phase_dominance` (chapter 5): normalise each criterion to 0..1, time-normalise each
  phase, and compare criteria with SPM paired t-tests over subjects to find which dominates
  where (Figures 5.1-5.8); :func:`criterion_series` computes the criteria along a trial.

Importing this package loads neither spm1d nor matplotlib: the statistics go through the adapter
:mod:`rhubm_qp.evaluate.analysis._spm`, imported when a test is run.
"""

from __future__ import annotations

from rhubm_qp.evaluate.analysis.null_space import NullSpaceConfigurations, null_space_configurations
from rhubm_qp.evaluate.analysis.phase_dominance import (
    N_POINTS,
    Cluster,
    CriterionSeries,
    PairComparison,
    PhaseDominance,
    PhaseSummary,
    criterion_series,
    normalise_minmax,
    phase_dominance,
    time_normalise,
)

__all__ = [
    "N_POINTS",
    "Cluster",
    "CriterionSeries",
    "NullSpaceConfigurations",
    "PairComparison",
    "PhaseDominance",
    "PhaseSummary",
    "criterion_series",
    "normalise_minmax",
    "null_space_configurations",
    "phase_dominance",
    "time_normalise",
]
