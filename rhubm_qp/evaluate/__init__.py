"""How human-like is each method's motion? RMS error per joint against measured angles.

For each trial: take the measured joint angles (from the marker pipeline), the hand trajectory
from their forward kinematics, start every method at the measured first frame, track, and
compute the RMS error per joint (eq. 6.21) against the measured angles::

    RMS_j = sqrt( mean_k (q_sim[k, j] - q_meas[k, j])^2 )

over the frames whose measured angles are reliable (``trial.flags`` False). Frames where the
tracker did not converge stay in the RMS (they are part of the method's output) and are
counted in ``frames.csv``.

Trials run in parallel in processes (``jobs``) or on a ``dask.distributed`` cluster
(``scheduler``). Each trial is computed by the same deterministic code whatever the
parallelism, and results are put back in the order of the trial list, so the tables are
identical bit for bit.
"""

from __future__ import annotations

from rhubm_qp.evaluate.results import (
    Evaluation,
    FitSummary,
    MethodOutcome,
    TrialKey,
    TrialOutcome,
    rms_per_joint,
)
from rhubm_qp.evaluate.run import TrialJob, evaluate, run_job
from rhubm_qp.evaluate.specs import DEFAULT_METHODS, KNOWN_METHODS, MethodSpec, parse_methods
from rhubm_qp.evaluate.trial import SUBJECT_LIMIT_MARGIN_DEG, evaluate_trial, subject_ranges

__all__ = [
    "DEFAULT_METHODS",
    "KNOWN_METHODS",
    "SUBJECT_LIMIT_MARGIN_DEG",
    "Evaluation",
    "FitSummary",
    "MethodOutcome",
    "MethodSpec",
    "TrialJob",
    "TrialKey",
    "TrialOutcome",
    "evaluate",
    "evaluate_trial",
    "parse_methods",
    "rms_per_joint",
    "run_job",
    "subject_ranges",
]
