"""``--personalise other-tasks``: each scored trial also tracked with its person's own prior.

For every scored trial (participant P, arm S, task T) and every method that reads a posture
prior's regressor (``qp_human``, ``wln_human``, a recipe of yours with a ``prior`` option;
not ``lookup``, whose table of the same task the person's other tasks cannot fill), the method
is run a second time as ``<label>+personal``: with the method's own prior (the shipped one, the
``--prior`` file, or in ``crossval`` the fold's, trained without P) adapted to P's arm S on
P's trials of arm S of the **other tasks only** (:func:`rhubm_qp.prior.personal.
personalise_prior`: a residual ridge on the shared prior, its penalty chosen by leave-one-task-
out inside those trials). Nothing of task T reaches the prediction of a trial of task T; the
method marks exactly the adapted-on trials as training data (``personal_trials``), and
:func:`~rhubm_qp.evaluate.crossval.crossval` refuses a result that learned from its own trial.

The person's trials are read once (the measured-trial cache), every task of the data set, not
only the scored ones; an arm with no trial of another task gets the shared prior unchanged
(its note says so), so that every trial has every method. A shared prior that learned from the
person (the shipped prior on the shipped people) is adapted all the same, and its results are
marked training data, as the shared method's are.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rhubm_qp.evaluate.priors import PRIOR_OPTION, takes_prior
from rhubm_qp.evaluate.results import TrialKey
from rhubm_qp.evaluate.specs import MethodSpec
from rhubm_qp.exceptions import RhubmError

#: The values of ``personalise`` (``--personalise``).
PERSONALISE_CHOICES: tuple[str, ...] = ("other-tasks",)
#: The label suffix of a personalised method.
PERSONAL_SUFFIX = "+personal"
#: Recipes that read a prior but are not personalised (the lookup table is of the same task).
NOT_PERSONALISED = frozenset({"lookup"})


def check_personalise(value: str | None) -> str | None:
    """``value`` if it is None or one of :data:`PERSONALISE_CHOICES`.

    Raises:
        RhubmError: Another value.
    """
    if value is None or value in PERSONALISE_CHOICES:
        return value
    raise RhubmError(
        f"personalise: expected one of {', '.join(PERSONALISE_CHOICES)}, got {value!r}"
    )


def personalisable(spec: MethodSpec) -> bool:
    """True if ``spec`` gets a ``+personal`` twin (module docstring)."""
    from rhubm_qp.ik.registry import resolve_recipe

    _, recipe = resolve_recipe(spec.method)
    name = getattr(recipe, "__name__", spec.method)
    return name not in NOT_PERSONALISED and takes_prior(spec)


def personal_specs(specs: Sequence[MethodSpec]) -> tuple[MethodSpec, ...]:
    """``specs`` and, after them, the ``+personal`` twin of each personalisable one (with the
    method's own prior option: the labels and methods of the tables)."""
    twins = [
        MethodSpec(spec.label + PERSONAL_SUFFIX, spec.method, spec.options)
        for spec in specs
        if personalisable(spec)
    ]
    if not twins:
        raise RhubmError(
            "personalise: none of the methods reads a posture prior (qp_human, wln_human or a "
            "recipe with a prior option): nothing to personalise"
        )
    return (*specs, *twins)


@dataclass
class OtherTasks:
    """The personaliser of ``--personalise other-tasks`` (module docstring): called per
    scored trial with its methods, it returns them and their ``+personal`` twins, each twin
    reading a personal prior file written into ``out`` (made once per person, arm, task and
    shared prior).

    Attributes:
        trials: Training trials (:class:`~rhubm_qp.prior.TrainingTrial`) of the scored people's
            arms, every task.
        out: Folder for the personal prior files.
        notes: One line per personal prior made: who, which arm and task it is for, what it
            was adapted on and what was chosen.
    """

    trials: Sequence[Any]
    out: Path
    notes: list[str] = field(default_factory=list)
    _files: dict[tuple[str, str, str, str], str] = field(default_factory=dict)

    def __call__(self, key: TrialKey, specs: Sequence[MethodSpec]) -> tuple[MethodSpec, ...]:
        twins = []
        for spec in specs:
            if not personalisable(spec):
                continue
            base = dict(spec.options).get(PRIOR_OPTION)
            path = self.prior_for(key, None if base is None else str(base))
            options = tuple(o for o in spec.options if o[0] != PRIOR_OPTION)
            twins.append(
                MethodSpec(
                    spec.label + PERSONAL_SUFFIX, spec.method, (*options, (PRIOR_OPTION, path))
                )
            )
        return (*specs, *twins)

    def prior_for(self, key: TrialKey, base: str | None) -> str:
        """The personal prior file for the trial ``key`` from the shared prior ``base`` (None:
        the shipped one), made on the first call."""
        from rhubm_qp.prior.personal import personal_record, personalise_prior
        from rhubm_qp.prior.shipped import cached_prior

        ident = (key.participant, key.side, key.task, base or "")
        if ident in self._files:
            return self._files[ident]
        shared = cached_prior(base)  # one that learned from the person: marked training data
        mine = [
            t
            for t in self.trials
            if t.participant == key.participant and t.side == key.side and t.task != key.task
        ]
        digest = hashlib.sha256((base or "shipped").encode()).hexdigest()[:8]
        folder = Path(self.out).absolute()
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / f"{key.participant}_{key.side}_{key.task}_{digest}.npz"
        where = f"{key.participant} {key.side} for {key.task}"
        if not mine:
            personal = shared.with_metadata(
                personal={
                    "participant": key.participant,
                    "sides": [key.side],
                    "tasks": [],
                    "trials": [],
                    "method": "shared prior",
                    "choice": "none",
                    "base_participants": list(shared.participants),
                }
            )
            self.notes.append(f"{where}: no trial of another task; the shared prior unchanged")
        else:
            personal = personalise_prior(
                shared,
                mine,
                command=f"--personalise other-tasks: {where}, without {key.task}",
            )
            record = personal_record(personal) or {}
            self.notes.append(
                f"{where}: {record.get('method')}"
                + (f" {record.get('value'):g}" if record.get("choice") != "none" else "")
                + f" on {len(mine)} trials of {', '.join(record.get('tasks', ()))}"
            )
        personal.save(path)
        self._files[ident] = str(path)
        return str(path)


def personalised_plan(
    folder: str,
    plan: Sequence[tuple[TrialKey, tuple[MethodSpec, ...]]],
    out: str | Path,
    cache: bool | str | Path | None,
    workers: Any = None,
    jobs: int = 1,
    scheduler: Any = None,
    progress: Any = False,
) -> tuple[list[tuple[TrialKey, tuple[MethodSpec, ...]]], tuple[str, ...]]:
    """``plan`` with each trial's ``+personal`` methods (:class:`~rhubm_qp.evaluate.personal.
    OtherTasks`: the person's trials of that arm, every task, read through ``cache``; the
    personal priors written into ``out``), and the personaliser's notes."""
    from rhubm_qp.evaluate.personal import OtherTasks
    from rhubm_qp.evaluate.training_data import collect_training_trials

    people = list(dict.fromkeys(key.participant for key, _ in plan))
    sides = list(dict.fromkeys(key.side for key, _ in plan))
    trials, _ = collect_training_trials(
        folder,
        participants=people,
        sides=sides,
        jobs=jobs,
        scheduler=scheduler,
        progress=bool(progress),
        cache=cache,
        workers=workers,
    )
    personaliser = OtherTasks(trials, Path(out))
    extended = [(key, personaliser(key, specs)) for key, specs in plan]
    return extended, tuple(personaliser.notes)


__all__ = [
    "NOT_PERSONALISED",
    "PERSONALISE_CHOICES",
    "PERSONAL_SUFFIX",
    "OtherTasks",
    "check_personalise",
    "personal_specs",
    "personalisable",
    "personalised_plan",
]
