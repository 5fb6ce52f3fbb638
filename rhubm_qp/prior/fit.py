"""Fitting everything ``qp_human`` learns from data, into one prior file (``rhubm-qp fit``).

:func:`fit_human_prior` on measured trials (a person's two arms and all their tasks in one
cross-validation group; a left arm mirrored into the right-arm frame, as the data sets read
it):

1. **the posture prior** (:func:`~rhubm_qp.prior.train_prior`): RBF ridge on every
   ``stride``-th reliable frame, its width and penalty chosen by an inner leave-one-
   participant-out grid (``gammas`` x ``lams``);
2. **out-of-fold priors**: for each training participant, the prior at the chosen width and
   penalty trained without them, predicting their trials (what the gains are fitted on: the
   gains then see the prior's error on people it has not seen, as the method will);
3. **the IK gains** (``gains="fit"``): the blend ``alpha``, the torso weight (the two that
   vary most between people and that the research found to matter) and the start offset (the
   share of the start posture's residual the prior's targets carry, :class:`~rhubm_qp.tasks.
   FramePrior`; the other weights stay at :data:`~rhubm_qp.prior.gains.DEFAULT_GAINS`), by
   Nelder-Mead on the mean 7-arm-joint RMS of the closed-form surrogate of the QP
   (:mod:`rhubm_qp.prior.surrogate`) over the training trials with their out-of-fold priors,
   from the defaults; ``gains="default"`` keeps the defaults;
4. **the velocity limits** (:func:`rhubm_qp.body.joint_speeds.speed_limits`: 1.5 x the peak speed,
   torso floor 60 deg/s) from the trials' times;
5. **the lookup table** (:func:`~rhubm_qp.prior.lookup.build_lookup`) of the same trials, for
   the ``lookup`` reference method.

The returned :class:`~rhubm_qp.prior.PosturePrior` holds them all (``ik`` section, ``lookup``)
and its metadata lists the training participants, sides and trials, the package version, the
inner-CV grid and scores, the gain search and the command: :meth:`~PosturePrior.save` writes
the one file.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from rhubm_qp.body.joint_speeds import HUMAN_SPEED_LIMITS_DEG_S, speed_limits
from rhubm_qp.exceptions import PriorError
from rhubm_qp.prior.gains import DEFAULT_GAINS, IKGains
from rhubm_qp.prior.lookup import LOOKUP_STRIDE, build_lookup
from rhubm_qp.prior.posture_prior import PosturePrior, TrainingTrial, train_prior
from rhubm_qp.prior.surrogate import SurrogateTrial, surrogate_score, surrogate_scores

#: The gains ``gains="fit"`` searches (the rest stay at their defaults).
FREE_GAINS = ("alpha", "torso", "start_offset")


@dataclass(frozen=True)
class FitSettings:
    """How :func:`fit_human_prior` fits (module docstring).

    Attributes:
        stride: Every stride-th reliable frame trains the prior.
        n_centres: RBF centres.
        gammas, lams: The inner-CV grid of the RBF width and the ridge penalty.
        seed: k-means seed.
        gains: ``"fit"`` (alpha and the torso weight by the surrogate) or ``"default"``.
        max_evaluations: Surrogate passes the gain search may take.
        gain_stride: Every gain_stride-th training trial enters the gain search (1: all).
        lookup_stride: Every lookup_stride-th reliable frame enters the lookup table.
        lookup: Build the lookup table.
    """

    stride: int = 4
    n_centres: int = 300
    gammas: tuple[float, ...] = (1.0, 2.0, 5.0)
    lams: tuple[float, ...] = (1e-4, 1e-3, 1e-2)
    seed: int = 0
    gains: Literal["fit", "default"] = "fit"
    max_evaluations: int = 40
    gain_stride: int = 1
    lookup_stride: int = LOOKUP_STRIDE
    lookup: bool = True

    def __post_init__(self) -> None:
        if self.gains not in ("fit", "default"):
            raise PriorError(f"fit gains: expected 'fit' or 'default', got {self.gains!r}")
        for name in ("stride", "n_centres", "max_evaluations", "gain_stride", "lookup_stride"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise PriorError(f"fit {name}: expected an integer >= 1, got {value!r}")

    def to_dict(self) -> dict[str, Any]:
        return {
            "stride": self.stride,
            "n_centres": self.n_centres,
            "gammas": list(self.gammas),
            "lams": list(self.lams),
            "seed": self.seed,
            "gains": self.gains,
            "max_evaluations": self.max_evaluations,
            "gain_stride": self.gain_stride,
            "lookup_stride": self.lookup_stride,
            "lookup": self.lookup,
        }


Progress = Callable[[str], None]


def _pack(gains: IKGains) -> np.ndarray:
    a = min(gains.alpha, 1.0 - 1e-6)  # alpha 1: the logit's edge
    return np.array([math.log(a / (1.0 - a)), math.log(gains.weights[0]), gains.start_offset])


def _unpack(theta: np.ndarray, base: IKGains) -> IKGains:
    alpha = 1.0 / (1.0 + math.exp(-float(theta[0])))
    alpha = min(max(alpha, 1e-4), 1.0)
    torso = math.exp(float(np.clip(theta[1], -12.0, 12.0)))
    offset = float(np.clip(theta[2], 0.0, 1.0))  # flat beyond [0, 1]: Nelder-Mead comes back
    g = base.with_group_weight("torso", torso)
    return IKGains(alpha, g.weights, g.elbow_cost, g.velocity_limits_deg_s, offset)


def _search(
    score: Callable[[IKGains], float],
    start: IKGains,
    max_evaluations: int,
    progress: Progress | None,
) -> tuple[IKGains, dict[str, Any]]:
    """The Nelder-Mead search of :func:`fit_gains`, the surrogate score given as ``score``."""
    from scipy.optimize import minimize

    t0 = time.perf_counter()
    seen: list[float] = []

    def objective(theta: np.ndarray) -> float:
        value = score(_unpack(theta, start))
        seen.append(value)
        if progress is not None:
            progress(f"gains: evaluation {len(seen)}, mean arm RMS {value:.3f} deg")
        return value

    x0 = _pack(start)
    result = minimize(
        objective,
        x0,
        method="Nelder-Mead",
        options={
            "maxfev": int(max_evaluations),
            "xatol": 0.05,
            "fatol": 0.005,
            "initial_simplex": x0
            + np.array([[0.0, 0.0, 0.0], [0.8, 0.0, 0.0], [0.0, 0.8, 0.0], [0.0, 0.0, -0.5]]),
        },
    )
    best = _unpack(result.x, start)
    record = {
        "free": list(FREE_GAINS),
        "start_arm_rms_deg": round(seen[0], 4),
        "best_arm_rms_deg": round(float(result.fun), 4),
        "evaluations": len(seen),
        "seconds": round(time.perf_counter() - t0, 1),
    }
    if float(result.fun) >= seen[0]:  # never worse than the defaults on the training data
        best = start
    return best, record


def fit_gains(
    trials: Sequence[SurrogateTrial],
    start: IKGains = DEFAULT_GAINS,
    max_evaluations: int = 40,
    progress: Progress | None = None,
) -> tuple[IKGains, dict[str, Any]]:
    """Alpha, the torso weight and the start offset minimising
    :func:`~rhubm_qp.prior.surrogate.surrogate_score` (Nelder-Mead on the logit of alpha, the
    log of the weight and the offset clipped to [0, 1], from ``start``).

    Returns:
        The gains, and a record: the start and best scores [deg], evaluations, seconds.
    """
    return _search(lambda gains: surrogate_score(trials, gains), start, max_evaluations, progress)


def fit_gains_together(
    problems: Sequence[Sequence[SurrogateTrial]],
    start: IKGains = DEFAULT_GAINS,
    max_evaluations: int = 40,
    progress: Sequence[Progress | None] | None = None,
) -> list[tuple[IKGains, dict[str, Any]]]:
    """:func:`fit_gains` of several independent problems (the folds of a cross-validation that
    one process fits), their searches in lockstep: each search runs in a thread of its own
    and waits at each evaluation until every search still running has asked for one; the
    candidates are then scored as one surrogate batch
    (:func:`~rhubm_qp.prior.surrogate.surrogate_scores`) and each search gets its own score.

    Part of a surrogate pass's cost is per iteration, whatever the rows, so k searches cost
    less than k times one. Every search sees exactly the scores it sees alone (a row's
    postures do not depend on the other rows), so each result is :func:`fit_gains`' of its
    problem, to the bit (``tests/test_prior_training.py``); only the ``seconds`` of the
    record are the shared search's.
    """
    count = len(problems)
    says: list[Progress | None] = [None] * count if progress is None else list(progress)
    if count == 1:
        return [fit_gains(problems[0], start, max_evaluations, says[0])]
    step = _Lockstep(count)
    results: list[tuple[IKGains, dict[str, Any]] | None] = [None] * count

    def run(index: int) -> None:
        try:
            results[index] = _search(
                lambda gains: step.score(index, gains), start, max_evaluations, says[index]
            )
        except BaseException as exc:  # handed to the coordinator, which raises it
            step.fail(exc)
        finally:
            step.leave()

    threads = [threading.Thread(target=run, args=(i,), daemon=True) for i in range(count)]
    for thread in threads:
        thread.start()
    try:
        step.coordinate(problems)
    finally:
        step.stop()
        for thread in threads:
            thread.join()
    if step.error is not None:
        raise step.error
    return [r for r in results if r is not None]


class _Lockstep:
    """The meeting point of :func:`fit_gains_together`'s searches (one lock, one condition)."""

    def __init__(self, count: int) -> None:
        self.cond = threading.Condition()
        self.active = count
        self.asked: dict[int, IKGains] = {}
        self.answers: dict[int, float] = {}
        self.error: BaseException | None = None
        self.stopped = False

    def score(self, index: int, gains: IKGains) -> float:
        """A search's evaluation: wait for the batch, return this search's score."""
        with self.cond:
            self.asked[index] = gains
            self.cond.notify_all()
            while index not in self.answers:
                if self.stopped:
                    raise PriorError("gain search stopped: another search failed")
                self.cond.wait()
            return self.answers.pop(index)

    def fail(self, exc: BaseException) -> None:
        with self.cond:
            if self.error is None:
                self.error = exc
            self.cond.notify_all()

    def leave(self) -> None:
        with self.cond:
            self.active -= 1
            self.cond.notify_all()

    def stop(self) -> None:
        with self.cond:
            self.stopped = True
            self.cond.notify_all()

    def coordinate(self, problems: Sequence[Sequence[SurrogateTrial]]) -> None:
        """Score the asked candidates, a batch each time every running search has asked."""
        while True:
            with self.cond:
                while self.error is None and self.active > 0 and len(self.asked) < self.active:
                    self.cond.wait()
                if self.error is not None or self.active == 0:
                    return
                asked, self.asked = self.asked, {}
            order = sorted(asked)
            scores = surrogate_scores([(problems[i], asked[i]) for i in order])
            with self.cond:
                self.answers.update(zip(order, scores, strict=True))
                self.cond.notify_all()


@dataclass
class _Fitting:
    """A fit between its stages (:func:`fit_human_priors`): the prior, its search's rows."""

    trials: list[TrainingTrial]
    people: list[str]
    prior: PosturePrior
    rows: list[SurrogateTrial] | None
    seconds: dict[str, float]
    started: float
    command: str


def _start_fit(
    trials: Sequence[TrainingTrial], settings: FitSettings, command: str, say: Progress
) -> _Fitting:
    """Steps 1-2 of the module docstring: the prior and the gain search's rows."""
    trials = list(trials)
    people = list(dict.fromkeys(t.participant for t in trials))
    if len(people) < 2:
        raise PriorError(
            f"fitting needs trials of at least 2 participants (inner cross-validation), got "
            f"{people}"
        )
    t0 = time.perf_counter()
    say(f"prior: {len(trials)} trials of {len(people)} participants, inner grid")
    prior, cv = train_prior(
        trials,
        stride=settings.stride,
        gammas=settings.gammas,
        lams=settings.lams,
        n_centres=settings.n_centres,
        seed=settings.seed,
        command=command,
    )
    seconds = {"prior": round(time.perf_counter() - t0, 1)}
    rows = None
    if settings.gains == "fit":
        t1 = time.perf_counter()
        chosen = trials[:: settings.gain_stride]
        rows = _out_of_fold(chosen, people, cv.gamma, cv.lam, settings, say)
        seconds["out_of_fold_priors"] = round(time.perf_counter() - t1, 1)
    return _Fitting(trials, people, prior, rows, seconds, t0, command)


def _finish_fit(
    fitting: _Fitting,
    settings: FitSettings,
    searched: tuple[IKGains, dict[str, Any]] | None,
    say: Progress,
) -> PosturePrior:
    """Steps 3-5 of the module docstring, the gains searched (None: the defaults)."""
    trials = fitting.trials
    gains = DEFAULT_GAINS
    gain_record: dict[str, Any] = {"free": [], "note": "defaults (gains='default')"}
    if searched is not None and fitting.rows is not None:
        gains, gain_record = searched
        gain_record["trials"] = len(fitting.rows)
    timed = [(t.q, t.time, t.valid) for t in trials if t.time is not None]
    if timed:
        limits, peaks = speed_limits(timed)
        velocity = {"peaks_deg_s": np.round(peaks, 1).tolist(), "trials": len(timed)}
    else:
        limits = np.asarray(HUMAN_SPEED_LIMITS_DEG_S)
        velocity = {"note": "no frame times: the package's default limits"}
    gains = IKGains(
        gains.alpha, gains.weights, gains.elbow_cost, tuple(limits.tolist()), gains.start_offset
    )
    lookup = build_lookup(trials, settings.lookup_stride) if settings.lookup else None
    from rhubm_qp._plumbing.version import __version__

    sides = sorted({t.side for t in trials if t.side is not None})
    out = fitting.prior.with_ik(**gains.to_dict(), fit=gain_record, velocity=velocity)
    out = out.with_lookup(lookup).with_metadata(
        package_version=__version__,
        training_participants=fitting.people,
        training_sides=sides,
        training_trials=[
            f"{t.participant} {t.task} #{t.number} ({t.side})" for t in trials if t.task is not None
        ],
        fit_settings=settings.to_dict(),
        fit_seconds={**fitting.seconds, "total": round(time.perf_counter() - fitting.started, 1)},
        command=fitting.command,
    )
    say(f"done in {time.perf_counter() - fitting.started:.0f} s")
    return out


def fit_human_prior(
    trials: Sequence[TrainingTrial],
    settings: FitSettings | None = None,
    *,
    command: str = "",
    progress: Progress | None = None,
) -> PosturePrior:
    """Fit the prior, the IK gains, the velocity limits and the lookup table (module docstring).

    Raises:
        PriorError: Fewer than two participants (the inner cross-validation needs them), or no
            usable frame.
    """
    settings = FitSettings() if settings is None else settings
    say = progress or (lambda message: None)
    fitting = _start_fit(trials, settings, command, say)
    searched = None
    if fitting.rows is not None:
        searched = fit_gains(fitting.rows, DEFAULT_GAINS, settings.max_evaluations, say)
    return _finish_fit(fitting, settings, searched, say)


def fit_human_priors(
    jobs: Sequence[tuple[Sequence[TrainingTrial], str]],
    settings: FitSettings | None = None,
) -> list[PosturePrior]:
    """:func:`fit_human_prior` of every ``(trials, command)``, the gain searches in lockstep
    (:func:`fit_gains_together`): the priors of a cross-validation's folds that one process
    fits, each the one :func:`fit_human_prior` gives (but the timings), in less time. The
    folds' priors are trained one after the other first (they share inner-CV designs:
    :func:`~rhubm_qp.prior.rbf_ridge.kept_statistics`). No progress messages.

    Raises:
        PriorError: As :func:`fit_human_prior`, for any job.
    """
    settings = FitSettings() if settings is None else settings

    def quiet(message: str) -> None:
        pass

    fittings = [_start_fit(trials, settings, command, quiet) for trials, command in jobs]
    searching = [f for f in fittings if f.rows is not None]
    found = fit_gains_together(
        [f.rows for f in searching if f.rows is not None], DEFAULT_GAINS, settings.max_evaluations
    )
    searched = dict(zip((id(f) for f in searching), found, strict=True))
    return [_finish_fit(f, settings, searched.get(id(f)), quiet) for f in fittings]


def _out_of_fold(
    trials: Sequence[TrainingTrial],
    people: Sequence[str],
    gamma: float,
    lam: float,
    settings: FitSettings,
    say: Progress,
) -> list[SurrogateTrial]:
    """Surrogate rows of the trials, each with the prior trained without its participant."""
    rows: list[SurrogateTrial] = []
    for person in people:
        mine = [t for t in trials if t.participant == person]
        if not mine:
            continue
        say(f"out-of-fold prior without {person}")
        others = [t for t in trials if t.participant != person]
        held, _ = train_prior(
            others,
            stride=settings.stride,
            gammas=(gamma,),
            lams=(lam,),
            n_centres=settings.n_centres,
            seed=settings.seed,
        )
        for t in mine:
            q = np.asarray(t.q, dtype=float)
            valid = np.ones(q.shape[0], bool) if t.valid is None else np.asarray(t.valid, bool)
            first = int(np.argmax(valid))
            hand = t.model.hand_pose(q[first:])
            pred = held.predict(t.model, hand)
            rows.append(
                SurrogateTrial(
                    t.model, hand, q[first], pred.q, pred.elbow, q[first:], valid[first:]
                )
            )
    return rows


__all__ = [
    "FREE_GAINS",
    "FitSettings",
    "fit_gains",
    "fit_gains_together",
    "fit_human_prior",
    "fit_human_priors",
]
