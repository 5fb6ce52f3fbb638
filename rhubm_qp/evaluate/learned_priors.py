"""A cross-validation training callback that fits the posture prior in each fold
(``rhubm-qp crossval --learn prior``).

:class:`PriorLearner` is a :data:`~rhubm_qp.evaluate.crossval.Train` callback: for a fold it
runs :func:`~rhubm_qp.prior.fit.fit_human_prior` on the *training* participants' trials only
(both arms of each; the prior, its inner-CV width and penalty, the IK gains, the velocity
limits and the lookup table), writes ``<out>/<fold>_<held out>/prior.npz`` and returns the
given methods, those that read a prior (``qp_human``, ``wln_human``, ``lookup``, a recipe of
yours with a ``prior`` option) with that file, the others as they are (labels the same in
every fold). It refuses a fold whose prior lists the held-out participant, and
:func:`~rhubm_qp.evaluate.crossval.crossval` checks every result again: nothing of the held-out
person can reach their own predictions.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from rhubm_qp.evaluate.crossval import Fold
from rhubm_qp.evaluate.priors import PRIOR_OPTION, takes_prior
from rhubm_qp.evaluate.specs import MethodSpec, parse_methods
from rhubm_qp.exceptions import RhubmError

#: The methods of the learned prior.
HUMAN_METHODS: tuple[str, ...] = ("qp_human", "wln_human", "lookup")
#: The methods of a cross-validation of the prior: the baselines, then the prior's methods.
DEFAULT_METHODS: str = "ln,wln_cwm," + ",".join(HUMAN_METHODS)


@dataclass
class PriorLearner:
    """Fits a prior per fold (module docstring).

    Attributes:
        trials: Training trials of every participant
            (:func:`~rhubm_qp.evaluate.training_data.collect_training_trials`); only the
            fold's training participants' are used.
        out: Folder for the folds' prior files.
        methods: The methods (default: ``ln, wln_cwm`` and :data:`HUMAN_METHODS`); those that
            read a prior get the fold's (a text with options, ``qp_human:velocity=false``,
            keeps its label).
        settings: :class:`~rhubm_qp.prior.fit.FitSettings` (None: the defaults).
        notes: Per fold number, what was fitted (width, penalty, gains, seconds).
        progress: Called with a message per stage, or None.
    """

    trials: Sequence[Any]
    out: Path
    methods: str | Sequence[str | MethodSpec] | None = None
    settings: Any = None
    notes: dict[int, list[str]] = field(default_factory=dict)
    progress: Any = None

    def train_folds(self, folds: Sequence[Fold], workers: Any) -> dict[int, list[MethodSpec]]:
        """Every fold's methods, the folds fitted on ``workers`` (a
        :class:`rhubm_qp._plumbing.parallel.Workers`), without progress messages per stage.

        The folds go out in as many groups as there are worker processes (one fold a job on
        dask, which places jobs itself), and a worker fits its group's folds together
        (:func:`~rhubm_qp.prior.fit.fit_human_priors`): their gain searches run in lockstep,
        one surrogate batch per evaluation, and their inner-CV designs are shared
        (:func:`rhubm_qp.prior.rbf_ridge.kept_statistics`). Every fold's prior file and notes
        are those :meth:`__call__` gives it (but the timings). :attr:`notes` as per fold."""
        quiet = replace(self, progress=None, notes={})
        say = self.progress
        held = {fold.number: fold.held_out for fold in folds}

        def done(count: int, total: int, outcome: Any) -> None:
            if say is not None:
                say(f"fold {outcome[0]} ({held[outcome[0]]} held out) fitted ({count}/{total})")

        groups = len(folds) if getattr(workers, "scheduler", None) is not None else workers.jobs
        groups = max(1, min(int(groups), len(folds)))
        jobs = [(quiet, tuple(folds[g::groups])) for g in range(groups)]
        results = {r[0]: r for r in workers.run(_fit_folds, jobs, len(folds), done)}
        out: dict[int, list[MethodSpec]] = {}
        for fold in folds:  # in the folds' order, whatever the groups
            _, specs, notes = results[fold.number]
            out[fold.number] = specs
            self.notes[fold.number] = notes
        return out

    def _training(self, fold: Fold) -> list[Any]:
        """The fold's training trials (none of its held-out participant's)."""
        training = set(fold.training)
        mine = [t for t in self.trials if t.participant in training]
        if not mine:
            raise RhubmError(f"fold {fold.number}: no training trial")
        if any(t.participant == fold.held_out for t in mine):
            raise RhubmError(f"fold {fold.number}: {fold.held_out} is among its training trials")
        return mine

    def __call__(self, fold: Fold) -> list[MethodSpec]:
        from rhubm_qp.prior.fit import fit_human_prior

        mine = self._training(fold)
        say = None
        if self.progress is not None:

            def say(message: str) -> None:
                self.progress(f"fold {fold.number} ({fold.held_out} held out): {message}")

        prior = fit_human_prior(mine, self.settings, command=_command(fold), progress=say)
        return self._keep(fold, prior, len(mine))

    def fit_together(self, folds: Sequence[Fold]) -> dict[int, list[MethodSpec]]:
        """:meth:`__call__` of every fold, fitted together in this process (the lockstep of
        :meth:`train_folds`' workers), without progress messages."""
        from rhubm_qp.prior.fit import fit_human_priors

        trainings = [self._training(fold) for fold in folds]
        priors = fit_human_priors(
            [(mine, _command(fold)) for mine, fold in zip(trainings, folds, strict=True)],
            self.settings,
        )
        return {
            fold.number: self._keep(fold, prior, len(mine))
            for fold, prior, mine in zip(folds, priors, trainings, strict=True)
        }

    def _keep(self, fold: Fold, prior: Any, trials: int) -> list[MethodSpec]:
        """Write a fold's prior, note it, and return the fold's methods."""
        from rhubm_qp.prior.gains import IKGains

        if fold.held_out in prior.participants:
            raise RhubmError(f"fold {fold.number}: the prior lists {fold.held_out}")
        folder = Path(self.out).absolute() / f"{fold.number}_{fold.held_out}"  # dask workers
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / "prior.npz"
        prior.save(path)
        gains = IKGains.from_dict(prior.ik)
        hyper = prior.metadata.get("hyperparameters", {})
        fit = prior.ik.get("fit", {})
        self.notes[fold.number] = [
            f"fold {fold.number} ({fold.held_out} held out): prior on {trials} trials of "
            f"{', '.join(sorted(fold.training))}; RBF gamma {hyper.get('gamma')}, lam "
            f"{hyper.get('lam')}; alpha {gains.alpha:.3f}, torso weight {gains.weights[0]:.1f}, "
            f"start offset {gains.start_offset:.2f}"
            + (
                f" (surrogate arm RMS {fit.get('start_arm_rms_deg')} -> "
                f"{fit.get('best_arm_rms_deg')} deg on the training folds)"
                if fit.get("free")
                else " (default gains)"
            )
        ]
        out = []
        for spec in parse_methods(self.methods or DEFAULT_METHODS):
            if takes_prior(spec):
                options = tuple(o for o in spec.options if o[0] != PRIOR_OPTION)
                spec = MethodSpec(spec.label, spec.method, (*options, (PRIOR_OPTION, str(path))))
            out.append(spec)
        return out


def _command(fold: Fold) -> str:
    return f"crossval fold {fold.number}: trained without {fold.held_out}"


def _fit_folds(
    job: tuple[PriorLearner, Sequence[Fold]],
) -> list[tuple[int, list[MethodSpec], list[str]]]:
    """A worker's job of :meth:`PriorLearner.train_folds`: ``[(fold number, methods, notes)]``
    of its group of folds, fitted together, with one BLAS thread (the workers are one a core:
    :mod:`rhubm_qp._plumbing.blas`)."""
    from rhubm_qp._plumbing.blas import one_blas_thread

    learner, folds = job
    with one_blas_thread():
        specs = learner.fit_together(folds)
    return [(fold.number, specs[fold.number], learner.notes[fold.number]) for fold in folds]


__all__ = ["DEFAULT_METHODS", "HUMAN_METHODS", "PriorLearner"]
