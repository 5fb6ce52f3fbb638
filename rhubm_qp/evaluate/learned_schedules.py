"""A cross-validation training callback that learns phase schedules (dissertation ch. 5 -> 6).

:class:`ScheduleLearner` is a :data:`~rhubm_qp.evaluate.crossval.Train` callback: for a fold
it runs the chapter-5 analysis
(:func:`~rhubm_qp.evaluate.analysis.schedule_learning.task_dominance`) on the *training*
participants' trials only, writes the learned schedules to ``<out>/<fold>_<held
out>/<variant>/<task>.toml``, and returns the given methods twice: as they are (the shipped
equal-fraction schedules) and with the learned schedules (label ``<method>+learned`` or
``<method>+learned[<variant>]``, option ``schedules`` = that folder). A task the analysis cannot
learn in a fold (fewer than two training participants with placed phases) gets no file there, so it
keeps its shipped schedule (the fold's ``notes`` say so).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from rhubm_qp.evaluate.crossval import Fold
from rhubm_qp.evaluate.schedules import SCHEDULES_OPTION
from rhubm_qp.evaluate.specs import MethodSpec, parse_methods
from rhubm_qp.exceptions import AnalysisError


@dataclass
class ScheduleLearner:
    """Learns schedules per fold (module docstring).

    Attributes:
        trials: Phase trials of every participant
            (:func:`~rhubm_qp.evaluate.analysis.trial_phases.collect_phase_trials`); only the
            training participants' are used in a fold.
        out: Folder for the learned schedules of every fold.
        methods: The methods to evaluate (each also with the learned schedules).
        variants: Name -> :class:`~rhubm_qp.evaluate.analysis.schedule_learning.DominanceSettings`;
            one learned variant per entry (one entry: label ``+learned``).
        tasks: The tasks to learn (default: those of the trials).
        notes: Per fold number, what could not be learned.
    """

    trials: Sequence[object]
    out: Path
    methods: str | Sequence[str | MethodSpec]
    variants: Mapping[str, object]
    tasks: Sequence[str] | None = None
    notes: dict[int, list[str]] = field(default_factory=dict)

    def __call__(self, fold: Fold) -> list[MethodSpec]:
        from rhubm_qp.evaluate.analysis.schedule_learning import learned_schedule, task_dominance
        from rhubm_qp.ik.phases import write_schedule

        tasks = self.tasks or list(dict.fromkeys(t.task for t in self.trials))  # type: ignore[attr-defined]
        base = parse_methods(self.methods if isinstance(self.methods, str) else list(self.methods))
        out = list(base)
        self.notes[fold.number] = []
        for name, settings in self.variants.items():
            folder = Path(self.out) / f"{fold.number}_{fold.held_out}" / name
            folder.mkdir(parents=True, exist_ok=True)
            for task in tasks:
                try:
                    result = task_dominance(
                        self.trials,  # type: ignore[arg-type]
                        task,
                        participants=fold.training,
                        settings=settings,  # type: ignore[arg-type]
                    )
                except AnalysisError as exc:
                    self.notes[fold.number].append(f"{name} {task}: shipped schedule ({exc})")
                    continue
                write_schedule(
                    learned_schedule(result),
                    folder / f"{task}.toml",
                    comments=[f"fold {fold.number}: learned without {fold.held_out}"],
                )
            suffix = "+learned" if len(self.variants) == 1 else f"+learned[{name}]"
            for spec in base:
                options = tuple(o for o in spec.options if o[0] != SCHEDULES_OPTION)
                out.append(
                    MethodSpec(
                        spec.label + suffix,
                        spec.method,
                        (*options, (SCHEDULES_OPTION, str(folder))),
                    )
                )
        return out


__all__ = ["ScheduleLearner"]
