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
from rhubm_qp.prior.surrogate import SurrogateTrial, surrogate_score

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
    from scipy.optimize import minimize

    t0 = time.perf_counter()
    seen: list[float] = []

    def objective(theta: np.ndarray) -> float:
        value = surrogate_score(trials, _unpack(theta, start))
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
    trials = list(trials)
    people = list(dict.fromkeys(t.participant for t in trials))
    if len(people) < 2:
        raise PriorError(
            f"fitting needs trials of at least 2 participants (inner cross-validation), got "
            f"{people}"
        )
    say = progress or (lambda message: None)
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
    gains = DEFAULT_GAINS
    gain_record: dict[str, Any] = {"free": [], "note": "defaults (gains='default')"}
    if settings.gains == "fit":
        t1 = time.perf_counter()
        chosen = trials[:: settings.gain_stride]
        rows = _out_of_fold(chosen, people, cv.gamma, cv.lam, settings, say)
        seconds["out_of_fold_priors"] = round(time.perf_counter() - t1, 1)
        gains, gain_record = fit_gains(rows, DEFAULT_GAINS, settings.max_evaluations, say)
        gain_record["trials"] = len(rows)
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
    out = prior.with_ik(**gains.to_dict(), fit=gain_record, velocity=velocity)
    out = out.with_lookup(lookup).with_metadata(
        package_version=__version__,
        training_participants=people,
        training_sides=sides,
        training_trials=[
            f"{t.participant} {t.task} #{t.number} ({t.side})" for t in trials if t.task is not None
        ],
        fit_settings=settings.to_dict(),
        fit_seconds={**seconds, "total": round(time.perf_counter() - t0, 1)},
        command=command,
    )
    say(f"done in {time.perf_counter() - t0:.0f} s")
    return out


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


__all__ = ["FREE_GAINS", "FitSettings", "fit_gains", "fit_human_prior"]
