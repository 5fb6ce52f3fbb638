"""Schedules learned from data: the chapter-5 analysis per task, then its dominant criteria as a
phase schedule (dissertation 6.2: the phase schedules come from chapter 5).

:func:`task_dominance` runs :func:`~rhubm_qp.evaluate.analysis.phase_dominance` on the trials of one
task (from :func:`~rhubm_qp.evaluate.analysis.trial_phases.collect_phase_trials`): every trial split
at its own phases from the motion, each criterion normalised over the trial's movement (onset to
offset) and each phase time-normalised, the trials of a participant averaged, SPM paired
t-tests over the participants. Trials whose phases the rule could not place (the fallback) are
left out, because their phase boundaries are not known; they are counted.

:func:`learned_schedule` turns the result into a :class:`~rhubm_qp.ik.phases.Schedule`: the rule's
phases (``segmentation`` = the task's rule, so each new trial gets its own phases), each phase's
dominant criterion (``none`` where no criterion dominates: no significant cluster, or a tie),
the mean phase fractions of the trials as the fallback, the task's payload, and an
``[analysis]`` table with the settings, the participants and the scores.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.criteria import CRITERIA
from rhubm_qp.evaluate.analysis.dominance_results import PhaseDominance, Rule
from rhubm_qp.evaluate.analysis.normalisation import N_POINTS, Normalisation, Orientation
from rhubm_qp.evaluate.analysis.phase_dominance import phase_dominance
from rhubm_qp.evaluate.analysis.trial_phases import PhaseTrial
from rhubm_qp.exceptions import AnalysisError
from rhubm_qp.ik.phases import RULES, Phase, Schedule

Array = NDArray[np.float64]


@dataclass(frozen=True)
class DominanceSettings:
    """The chapter-5 settings (:func:`~rhubm_qp.evaluate.analysis.phase_dominance`'s arguments).

    The rule defaults to ``"mean_pairwise"`` (``phase_dominance``'s own default is
    ``"all_others"``): with seven criteria and eight participants, being significantly above
    all six others at the same time is rare, and on the 64 shipped UE ADL trials
    ``"all_others"`` leaves 5 of the 12 task phases without a dominant criterion (so without
    gradient weights), ``"mean_pairwise"`` none. ``rhubm-qp crossval --rule
    mean_pairwise,all_others`` compares the two on held-out participants.

    Raises:
        CriterionError: An alpha outside (0, 1), an unknown rule, normalisation or orientation.
        ScheduleError: ``n_points`` < 2.
    """

    alpha: float = 0.05
    rule: Rule = "mean_pairwise"
    n_points: int = N_POINTS
    normalisation: Normalisation = "trial"
    orientation: Orientation = "value"
    criteria: tuple[str, ...] = tuple(CRITERIA)

    def __post_init__(self) -> None:
        from rhubm_qp.evaluate.analysis.phase_dominance import _check_options

        _check_options(self.alpha, self.n_points, self.normalisation, self.orientation, self.rule)

    def as_table(self) -> dict[str, Any]:
        return {
            "alpha": float(self.alpha),
            "rule": self.rule,
            "n_points": int(self.n_points),
            "normalisation": self.normalisation,
            "orientation": self.orientation,
            "criteria": list(self.criteria),
        }


@dataclass(frozen=True)
class TaskDominance:
    """The chapter-5 analysis of one task.

    Attributes:
        task: Task name.
        dominance: The SPM result (phases, curves, comparisons, summaries).
        trials: The trials analysed (phases placed by the rule).
        left_out: Trials left out: the rule fell back on them.
        settings: The settings.
    """

    task: str
    dominance: PhaseDominance
    trials: tuple[PhaseTrial, ...]
    left_out: tuple[PhaseTrial, ...]
    settings: DominanceSettings

    @property
    def participants(self) -> tuple[str, ...]:
        return self.dominance.subjects


def task_dominance(
    trials: Iterable[PhaseTrial],
    task: str,
    *,
    participants: Iterable[str] | None = None,
    settings: DominanceSettings | None = None,
) -> TaskDominance:
    """The chapter-5 analysis of ``task`` over its trials (module docstring).

    Args:
        trials: Phase trials of any tasks; those of ``task`` (and ``participants``) are used.
        participants: Only these participants (e.g. a training fold); default all.
        settings: The analysis settings.

    Raises:
        AnalysisError: Fewer than two participants with a trial whose phases were placed.
    """
    chosen = settings or DominanceSettings()
    wanted = None if participants is None else {str(p) for p in participants}
    mine = [
        t for t in trials if t.ok and t.task == task and (wanted is None or t.participant in wanted)
    ]
    used = tuple(t for t in mine if t.segmentation is not None and not t.segmentation.fallback)
    left = tuple(t for t in mine if t.segmentation is None or t.segmentation.fallback)
    people = sorted({t.participant for t in used})
    if len(people) < 2:
        raise AnalysisError(
            f"task {task}: {len(people)} participant(s) with phases placed by the rule "
            f"({len(left)} trial(s) fell back); the paired tests need at least 2"
        )
    used = tuple(sorted(used, key=lambda t: (t.participant, t.number)))
    names = used[0].segmentation.phases  # type: ignore[union-attr]
    result = phase_dominance(
        [t.criteria for t in used],
        [list(t.segmentation.movement_edges()) for t in used],  # type: ignore[union-attr]
        subjects=[t.participant for t in used],
        criteria=chosen.criteria,
        phase_names=names,
        alpha=chosen.alpha,
        n_points=chosen.n_points,
        normalisation=chosen.normalisation,
        orientation=chosen.orientation,
        rule=chosen.rule,
    )
    return TaskDominance(task, result, used, left, chosen)


def learned_schedule(result: TaskDominance, payload: str | float | None = None) -> Schedule:
    """The schedule that :func:`task_dominance` found (module docstring).

    Args:
        result: The task's analysis.
        payload: Payload of the schedule (default: that of the task's shipped schedule).
    """
    rule = RULES[result.trials[0].segmentation.rule]  # type: ignore[union-attr]
    fractions = _mean_fractions([t.segmentation.fractions() for t in result.trials])  # type: ignore[union-attr]
    summaries = {s.phase: s for s in result.dominance.summaries}
    phases = []
    for i, name in enumerate(rule.phase_names):
        summary = summaries[name]
        if summary.dominant is not None:
            why = f"{summary.dominant} dominant over {100 * summary.score:.0f} % of the phase"
        elif summary.tied:
            why = f"no dominant criterion: {', '.join(summary.tied)} tie"
        else:
            why = "no dominant criterion: no significant difference"
        phases.append(
            Phase(
                name,
                summary.dominant,
                fractions[i],
                fractions[i + 1],
                description=f"{rule.phases[name]}; {why}",
            )
        )
    if payload is None:
        from rhubm_qp.ik.phases import available_schedules, load_schedule

        shipped = result.task in available_schedules()
        payload = load_schedule(result.task).payload if shipped else None
    analysis = {
        **result.settings.as_table(),
        "participants": list(result.participants),
        "trials": len(result.trials),
        "trials_left_out": [t.key for t in result.left_out],
        "scores": {
            s.phase: {c: round(float(v), 4) for c, v in s.scores.items()}
            for s in result.dominance.summaries
        },
    }
    return Schedule(
        name=result.task,
        description=(
            f"{result.task}: phases from the motion (rule {rule.name!r}), dominant criteria by "
            f"SPM over {len(result.participants)} participants (rhubm-qp analyse dominance)"
        ),
        payload=payload,
        phases=tuple(phases),
        units="fraction",
        source=f"rhubm-qp analyse dominance; segmentation: {rule.source}",
        segmentation=rule.name,
        analysis=analysis,
    )


def _mean_fractions(rows: Sequence[Sequence[float]]) -> list[float]:
    """Mean phase-start fractions (P + 1,) with 0 and 1 exact and strictly increasing."""
    mean: Array = np.round(np.asarray(rows, float).mean(axis=0), 6)
    mean[0], mean[-1] = 0.0, 1.0
    if np.any(np.diff(mean) <= 0.0):  # cannot happen for valid segmentations; keep it safe
        mean = np.linspace(0.0, 1.0, mean.size)
    return [float(f) for f in mean]


__all__ = ["DominanceSettings", "TaskDominance", "learned_schedule", "task_dominance"]
