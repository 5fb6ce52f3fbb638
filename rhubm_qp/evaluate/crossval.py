"""Leave-one-participant-out cross-validation of anything learned from data.

For ``K`` participants there are ``K`` folds; fold ``k`` holds participant ``k`` out and
trains on the others. A *training callback* gets the :class:`Fold` (its training participants)
and returns the methods to evaluate on the held-out participant: method names or
:class:`~rhubm_qp.evaluate.MethodSpec` s whose options carry what was learned (a schedules
folder, a prior's file, fitted weights). The labels must be the same in every fold (the
options may differ), so that the held-out results pool into one table per method. Nothing of
the held-out participant reaches the callback.

The held-out participants' trials then run as one evaluation (in processes or on dask, as
:func:`~rhubm_qp.evaluate.evaluate`), each with its own fold's methods; every result row gets
its ``fold``. Training runs in this process, fold after fold, before the tracking starts.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rhubm_qp.evaluate.protocols import (
    PROTOCOL_PRIOR_OPTION,
    protocol_of,
    protocol_prior,
    with_protocols,
)
from rhubm_qp.evaluate.results import Evaluation, TrialKey
from rhubm_qp.evaluate.run import _check_run_arguments, run_plan
from rhubm_qp.evaluate.specs import MethodSpec, parse_methods
from rhubm_qp.exceptions import RhubmError


@dataclass(frozen=True)
class Fold:
    """One fold: its number (1-based), the held-out participant and the training ones."""

    number: int
    held_out: str
    training: tuple[str, ...]


def lopo_folds(participants: Iterable[str]) -> tuple[Fold, ...]:
    """One fold per participant, in the given order.

    Raises:
        RhubmError: Fewer than two participants, or one listed twice.
    """
    people = [str(p) for p in participants]
    if len(set(people)) != len(people):
        raise RhubmError(f"participants: listed twice in {people}")
    if len(people) < 2:
        raise RhubmError(
            f"leave-one-participant-out needs at least 2 participants, got {len(people)}"
        )
    return tuple(Fold(i + 1, p, tuple(q for q in people if q != p)) for i, p in enumerate(people))


Train = Callable[[Fold], Sequence[str | MethodSpec] | str]


@dataclass(frozen=True)
class CrossValidation:
    """The held-out results of every fold.

    Attributes:
        evaluation: The held-out participants' outcomes, as one evaluation (``methods`` are
            the first fold's specs; the labels are the same in every fold).
        folds: The folds.
        methods: Per fold number, the specs it evaluated with (what it learned).
        seconds_training: Wall time of the training callbacks [s].
    """

    evaluation: Evaluation
    folds: tuple[Fold, ...]
    methods: dict[int, tuple[MethodSpec, ...]]
    seconds_training: float = 0.0

    def fold_of(self, participant: str) -> int:
        for fold in self.folds:
            if fold.held_out == participant:
                return fold.number
        raise KeyError(participant)

    def rms_rows(self) -> list[dict[str, Any]]:
        """The evaluation's rows (the columns of ``evaluate``'s ``rms.csv``) with the ``fold``
        of each."""
        return [
            {**row, "fold": self.fold_of(row["participant"])} for row in self.evaluation.rms_rows()
        ]

    def measure_rows(self) -> list[dict[str, Any]]:
        """The evaluation's per-trial measures (``measures.csv``) with the ``fold`` of each."""
        return [
            {**row, "fold": self.fold_of(row["participant"])}
            for row in self.evaluation.measure_rows()
        ]


def crossval(
    folder: str | Path,
    train: Train,
    *,
    participants: Iterable[str] | None = None,
    tasks: Iterable[str] | None = None,
    side: str | None = None,
    sides: str | Iterable[str] | None = None,
    jobs: int = 1,
    scheduler: str | Any | None = None,
    progress: bool | Callable[[int, int, Any], None] = False,
    tol_mm: float = 1.0,
    tol_deg: float = 1.0,
    limits: str = "table",
    schedules: str | Path | None = None,
    cache: bool | str | Path | None = None,
    workers: Any = None,
    protocol: str | Iterable[str] | None = None,
    personalise: str | None = None,
    personal_dir: str | Path | None = None,
) -> CrossValidation:
    """Leave-one-participant-out cross-validation (module docstring).

    Args:
        folder: A data-set folder (as :func:`~rhubm_qp.evaluate.evaluate`).
        train: The training callback: fold -> methods for its held-out participant.
        participants: The participants (folds); default all of the data set.
        tasks, sides, jobs, scheduler, progress, tol_mm, tol_deg, limits, schedules: As
            :func:`~rhubm_qp.evaluate.evaluate` (``sides`` None: every side present; a
            person's two arms are in the same fold). ``side``: one side (the former argument).
        cache: The measured-trial cache (:mod:`rhubm_qp.datasets.trial_cache`; as
            :func:`~rhubm_qp.evaluate.evaluate`: None the default folder, False none, or a
            folder, e.g. the one filled while collecting what the callback learns from); trials
            found there are not read again.
        workers: A :class:`rhubm_qp._plumbing.parallel.Workers` to track on (e.g. those the training
            data were read on); overrides ``jobs`` and ``scheduler``.
        protocol: ``"measured"`` (None), ``"cold"``, ``"position-only"`` or several,
            comma-separated (:mod:`rhubm_qp.evaluate.protocols`): each fold's methods under each,
            the cold ones with the fold's prior (the first prior option among its methods).
        personalise, personal_dir: As :func:`~rhubm_qp.evaluate.evaluate`: each fold's
            prior-reading methods also run as ``<label>+personal``, the fold's prior (trained
            without the held-out person) adapted per trial to the held-out person's arm on
            their trials of the other tasks only.

    Raises:
        RhubmError: Fewer than 2 participants, no trial, bad arguments, a callback whose
            labels differ between folds, or a method that learned from the participant it is
            evaluated on (a leak).
    """
    from rhubm_qp.body.model import JOINT_NAMES
    from rhubm_qp.datasets import open_dataset
    from rhubm_qp.evaluate.run import _sides

    if limits not in ("table", "subject"):
        raise RhubmError(f"limits: expected 'table' or 'subject', got {limits!r}")
    dataset = open_dataset(folder)
    people = list(dataset.participants if participants is None else participants)
    folds = lopo_folds(people)
    wanted = None if tasks is None else list(tasks)
    chosen = _sides(sides if sides is not None or side is None else [side], dataset.sides)
    files = [f for s in chosen for f in dataset.trial_files(people, wanted, side=s)]
    if not files:
        raise RhubmError(f"no trial in {folder} matches participants={people} tasks={tasks}")
    t0 = time.perf_counter()
    methods: dict[int, tuple[MethodSpec, ...]] = {}
    given = _train_folds(train, folds, workers, jobs, scheduler)
    for fold in folds:
        fold_specs = parse_methods(given[fold.number] if given else train(fold))
        specs = tuple(with_protocols(fold_specs, protocol))
        _check_protocol_priors(specs, fold)
        built = _check_run_arguments(specs, jobs, tol_mm, tol_deg, schedules)
        for spec, method in zip(specs, built, strict=True):  # a leak fails before any tracking
            seen = tuple(getattr(method, "training_participants", ()) or ())
            if fold.held_out in seen:
                raise RhubmError(
                    f"cross-validation leak: {spec.label} in fold {fold.number} learned from "
                    f"{fold.held_out}, whom the fold holds out (its training participants: "
                    f"{', '.join(seen)})"
                )
        labels = [s.label for s in specs]
        first = [s.label for s in methods.get(1, specs)]
        if labels != first:
            raise RhubmError(
                f"fold {fold.number} ({fold.held_out} held out): the training callback "
                f"returned methods {labels}, fold 1 returned {first}; the labels must match"
            )
        methods[fold.number] = specs
    trained = time.perf_counter() - t0
    keys: dict[tuple[str, str], list[TrialKey]] = {}  # the trials of each person and arm
    for f in files:
        keys.setdefault((f.participant, f.side), []).append(
            TrialKey(f.participant, f.task, f.number, f.side)
        )
    fold_of = {fold.held_out: fold for fold in folds}
    plan = [
        (key, methods[fold_of[person].number])
        for (person, _), group in keys.items()
        for key in group
    ]
    t1 = time.perf_counter()
    outcomes, table_specs, notes = run_plan(
        str(folder),
        plan,
        methods[1],
        personalise=personalise,
        personal_dir=personal_dir,
        tol_mm=tol_mm,
        tol_deg=tol_deg,
        limits=limits,
        schedules=schedules,
        cache=cache,
        workers=workers,
        jobs=jobs,
        scheduler=scheduler,
        progress=progress,
    )
    _check_no_leak(outcomes)  # and again on every result
    evaluation = Evaluation(
        tuple(outcomes),
        table_specs,
        JOINT_NAMES,
        time.perf_counter() - t1,
        tol_mm,
        tol_deg,
        limits,
        personal_notes=notes,
    )
    return CrossValidation(evaluation, folds, methods, trained)


def _check_protocol_priors(specs: Sequence[MethodSpec], fold: Fold) -> None:
    """Refuse a cold protocol whose prior (the start posture, the lengths, the orientation)
    learned from the fold's held-out participant."""
    for spec in specs:
        if protocol_of(spec) == "measured":
            continue
        seen = tuple(getattr(protocol_prior(spec), "participants", ()) or ())
        if fold.held_out in seen:
            name = dict(spec.options).get(PROTOCOL_PRIOR_OPTION, "shipped")
            raise RhubmError(
                f"cross-validation leak: {spec.label} in fold {fold.number} starts from the prior "
                f"{name}, which learned from {fold.held_out}, whom the fold holds out (its "
                f"training participants: {', '.join(seen)}); give each fold a prior of its own "
                "(crossval --learn prior, or a method with a prior option in each fold)"
            )


def _train_folds(
    train: Train, folds: Sequence[Fold], workers: Any, jobs: int, scheduler: Any
) -> dict[int, Any] | None:
    """The folds' methods from a callback that trains folds on worker processes (one with a
    ``train_folds(folds, workers)`` method: :class:`~rhubm_qp.evaluate.learned_priors.
    PriorLearner`), on ``workers`` or on new ones of ``jobs``/``scheduler``; None for any
    other callback (called per fold, in this process) or with one job."""
    train_folds = getattr(train, "train_folds", None)
    if train_folds is None:
        return None
    if workers is not None:
        return dict(train_folds(folds, workers)) if workers.parallel else None
    if jobs <= 1 and scheduler is None:
        return None
    from rhubm_qp._plumbing.parallel import Workers

    with Workers(jobs, scheduler) as own:
        return dict(train_folds(folds, own))


def _check_no_leak(outcomes: Sequence[Any]) -> None:
    """Refuse results of a method that learned from the participant it was evaluated on."""
    for outcome in outcomes:
        for m in getattr(outcome, "methods", ()):
            if m.learned_from(outcome.key):
                personal = [" ".join(t) for t in m.personal_trials]
                raise RhubmError(
                    f"cross-validation leak: {m.label} on {outcome.key} learned from "
                    f"{outcome.key.participant} (its training participants: "
                    f"{', '.join(m.training_participants)}"
                    + (f"; adapted on {', '.join(personal)}" if personal else "")
                    + ")"
                )


__all__ = ["CrossValidation", "Fold", "Train", "crossval", "lopo_folds"]
