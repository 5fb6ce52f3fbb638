"""A learned posture prior: from a hand pose to the posture people take (and where the elbow is).

``prior.predict(model, hand)`` returns, per hand pose, the 10 joint angles ``q*`` [rad] a
person would take and the elbow centre relative to the shoulder centre divided by the arm
length (base frame). It is trained on measured trials of several people
(:func:`train_prior`) and judged by leave-one-participant-out cross-validation; the IK uses it
as the target of a posture cost in the null space of the hand task.

Targets (:data:`TARGETS`): the 10 measured joint angles as the trial gives them (continuous in
time, no wrap: the loaders unwrap each angle and centre it, so no joint of the shipped data
crosses +-180 deg and a mean of angles is a meaningful angle), then ``(elbow - shoulder) / L``
(3 columns) computed from the measured posture. The elbow target does not depend on the angle
convention and is well defined where the shoulder's plane of elevation is not (the hanging
arm).
"""

from __future__ import annotations

import time
from collections import OrderedDict
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.joints import JOINT_NAMES
from rhubm_qp.exceptions import PriorError
from rhubm_qp.prior.features import PriorFeatures
from rhubm_qp.prior.io import read_prior_file, write_prior_file
from rhubm_qp.prior.lookup import LookupTable
from rhubm_qp.prior.rbf_ridge import CVResult, RBFRidge, _digest, fit_rbf_ridge

Array = NDArray[np.float64]

#: Target columns of a prior: the model's 10 joints, then the scaled elbow offset.
TARGETS: tuple[str, ...] = (*JOINT_NAMES, "elbow_x", "elbow_y", "elbow_z")
#: Target columns the training's inner CV scores: the 7 arm joints.
ARM_COLUMNS: tuple[int, ...] = (3, 4, 5, 6, 7, 8, 9)


class PriorPrediction(NamedTuple):
    """What a prior predicts for N hand poses.

    Attributes:
        q: (N, 10) joint angles [rad].
        elbow: (N, 3) elbow centre minus shoulder centre, divided by the arm length, base frame.
    """

    q: Array
    elbow: Array


@dataclass(frozen=True)
class TrainingTrial:
    """One measured trial to train on.

    Attributes:
        participant: Who (the cross-validation group).
        model: That person's model (lengths for the features and the elbow target).
        q: (N, 10) measured joint angles [rad]; the hand poses are their forward kinematics.
        task: Task name (used only by a prior with a task feature, and the lookup table).
        valid: (N,) frames to use (None: all).
        time: (N,) frame times [s] (the velocity limits of ``rhubm-qp fit``), or None.
        side: The arm (``"R"``, ``"L"``: a left arm mirrored, as the data sets read it), or
            None.
        number: The trial number, or None.
    """

    participant: str
    model: Any
    q: Array
    task: str | None = None
    valid: NDArray[np.bool_] | None = None
    time: Array | None = None
    side: str | None = None
    number: int | None = None


@dataclass(frozen=True)
class PosturePrior:
    """A trained posture prior (module docstring).

    Attributes:
        features: The feature map.
        regressor: The fitted regressor (features -> :data:`TARGETS`).
        participants: The people it was trained on.
        metadata: How it was made: ``package_version``, ``created``, ``hyperparameters``,
            ``cv`` (the inner CV grid and scores), ``frames``, ``stride``, ``command``.
        ik: Parameters for the IK that uses the prior (gains, weights), as fitted by the
            caller; stored in the same file. Empty until set with :meth:`with_ik`.
        lookup: The nearest-neighbour lookup table of the same training frames
            (:mod:`rhubm_qp.prior.lookup`), or None; set with :meth:`with_lookup`.
    """

    features: PriorFeatures
    regressor: RBFRidge
    participants: tuple[str, ...]
    metadata: Mapping[str, Any] = field(default_factory=dict)
    ik: Mapping[str, Any] = field(default_factory=dict)
    lookup: LookupTable | None = None

    def __post_init__(self) -> None:
        if self.regressor.n_features != self.features.size:
            raise PriorError(
                f"regressor takes {self.regressor.n_features} features, the feature map gives "
                f"{self.features.size}"
            )
        if self.regressor.n_targets != len(TARGETS):
            raise PriorError(
                f"regressor predicts {self.regressor.n_targets} targets, expected {len(TARGETS)}"
            )

    def predict(
        self, model: Any, hand: Any, phase: Any = None, task: str | None = None
    ) -> PriorPrediction:
        """Predicted postures for hand poses (N, 4, 4) or (4, 4) of ``model`` (vectorised).

        ``phase`` and ``task`` as in :meth:`PriorFeatures.compute`.
        """
        y = self.regressor.predict(self.features.compute(model, hand, phase, task))
        return PriorPrediction(y[:, :10], y[:, 10:13])

    def for_model(self, model: Any) -> ModelPrior:
        """The prior bound to one person's model: per-frame calls without re-deriving anchors."""
        return ModelPrior(self, model)

    def with_ik(self, **parameters: Any) -> PosturePrior:
        """A copy holding IK parameters (JSON-able values: numbers, lists, strings)."""
        merged = {**dict(self.ik), **parameters}
        return PosturePrior(
            self.features, self.regressor, self.participants, self.metadata, merged, self.lookup
        )

    def with_lookup(self, table: LookupTable | None) -> PosturePrior:
        """A copy holding a lookup table (None: without one)."""
        return PosturePrior(
            self.features, self.regressor, self.participants, self.metadata, self.ik, table
        )

    def with_metadata(self, **entries: Any) -> PosturePrior:
        """A copy with entries added to :attr:`metadata` (JSON-able values)."""
        merged = {**dict(self.metadata), **entries}
        return PosturePrior(
            self.features, self.regressor, self.participants, merged, self.ik, self.lookup
        )

    def save(self, path: Any) -> None:
        """Write the prior to one ``.npz`` file (format: :mod:`rhubm_qp.prior.io`)."""
        save_prior(self, path)


class ModelPrior:
    """A :class:`PosturePrior` bound to one model: ``predict_one(hand)`` per frame.

    The anchors (upright shoulder centre, arm length, hand length) are computed once.
    """

    def __init__(self, prior: PosturePrior, model: Any) -> None:
        self.prior = prior
        self.model = model
        self._shoulder0, self._arm, self._hand_length = prior.features.anchor(model)
        self._x = np.empty(prior.features.size)

    def predict(self, hand: Array, phase: Any = None, task: str | None = None) -> PriorPrediction:
        """As :meth:`PosturePrior.predict` for this model; ``hand`` (N, 4, 4) float, unchecked."""
        x = self.prior.features._compute(
            hand, self._shoulder0, self._arm, self._hand_length, phase, task
        )
        y = self.prior.regressor.predict(x)
        return PriorPrediction(y[:, :10], y[:, 10:13])

    def predict_one(
        self, hand: Array, phase: float | None = None, task: str | None = None
    ) -> tuple[Array, Array]:
        """``(q* (10,), elbow (3,))`` for one hand pose (4, 4) [m] (float, unchecked)."""
        f = self.prior.features
        x = self._x
        r = hand[:3, :3]
        x[:3] = (hand[:3, 3] + self._hand_length * r[:, 1] - self._shoulder0) / self._arm
        x[3:12] = f.w_rot * r.ravel()
        col = 12
        if f.w_phase > 0.0:
            if phase is None:
                raise PriorError("this prior has a phase feature: predict_one needs phase=")
            x[col] = f.w_phase * phase
            col += 1
        if f.w_task > 0.0:
            x[col:] = 0.0
            x[col + f.task_index(task)] = f.w_task
        y = self.prior.regressor.predict_one(x)
        return y[:10], y[10:13]


def training_targets(model: Any, q: Array) -> Array:
    """Targets (N, 13) of measured postures (N, 10): q, then (elbow - shoulder) / L."""
    lm = model.landmarks(q)
    arm = float(model.subject.upper_arm + model.subject.forearm)
    return np.hstack([q, (lm["elbow"] - lm["shoulder"]) / arm])


#: Trials whose training rows are kept per process (:func:`trial_rows`).
KEPT_TRIALS = 512
_ROWS: OrderedDict[tuple[Any, ...], tuple[Any, Array, Array]] = OrderedDict()


def _trial_rows(
    tr: TrainingTrial, features: PriorFeatures, stride: int
) -> tuple[Array, Array] | None:
    q = np.asarray(tr.q, dtype=float)
    if q.ndim != 2 or q.shape[1] != 10:
        raise PriorError(f"{tr.participant}: q must be (N, 10), got {q.shape}")
    keep = np.ones(q.shape[0], bool) if tr.valid is None else np.asarray(tr.valid, bool)
    keep &= np.all(np.isfinite(q), axis=1)
    idx = np.nonzero(keep)[0][:: max(1, int(stride))]
    if idx.size == 0:
        return None
    hand = tr.model.hand_pose(q)
    # phase from the whole trial, then the rows kept
    x = features.compute(tr.model, hand, task=tr.task)[idx]
    return x, training_targets(tr.model, q[idx])


def trial_rows(
    tr: TrainingTrial, features: PriorFeatures, stride: int
) -> tuple[Array, Array] | None:
    """A trial's training rows ``(features (n, F), targets (n, 13))`` for :func:`train_prior`:
    every ``stride``-th reliable, finite frame (None: no such frame).

    Kept per process (read-only; :data:`KEPT_TRIALS`, the oldest leaves first): a fit trains
    the prior and then an out-of-fold prior per participant on the same trials, and the folds
    of a cross-validation that one process fits share most of theirs, so each trial's hand
    poses, features and targets were computed nine times a fold. The key is the trial's
    model (the object, kept with the entry: a model is not changed after it is built), the
    bytes of its angles and reliable frames, its task, the feature map and the stride; a hit
    returns what the computation gives on the same inputs (it is deterministic).
    """
    q = np.asarray(tr.q)
    valid = None if tr.valid is None else np.asarray(tr.valid)
    arrays = [q] if valid is None else [q, valid]
    key = (id(tr.model), _digest(*arrays), tr.task, features, int(stride))
    entry = _ROWS.get(key)
    if entry is not None and entry[0] is tr.model:
        _ROWS.move_to_end(key)
        return entry[1], entry[2]
    rows = _trial_rows(tr, features, stride)
    if rows is None:
        return None
    for array in rows:
        array.flags.writeable = False  # shared by every hit: nobody may change it
    _ROWS[key] = (tr.model, *rows)
    while len(_ROWS) > KEPT_TRIALS:
        _ROWS.popitem(last=False)
    return rows


def train_prior(
    trials: Iterable[TrainingTrial],
    features: PriorFeatures | None = None,
    *,
    stride: int = 2,
    gammas: Sequence[float] = (1.0, 2.0, 5.0),
    lams: Sequence[float] = (1e-4, 1e-3, 1e-2),
    n_centres: int = 500,
    seed: int = 0,
    command: str = "",
) -> tuple[PosturePrior, CVResult]:
    """Train a posture prior; the RBF width and ridge penalty are chosen by leave-one-
    participant-out CV inside ``trials`` (:func:`~rhubm_qp.prior.rbf_ridge.fit_rbf_ridge`,
    scored on the 7 arm joints).

    Args:
        trials: Measured trials; a person's trials (both arms, all tasks) share one group.
        features: The feature map (default: task-free, ``w_rot = 0.3``).
        stride: Use every ``stride``-th frame (the data are 100 Hz, low-passed at 10 Hz:
            neighbouring frames add little).
        gammas, lams, n_centres, seed: The regressor's grid and size.
        command: How it was made (stored in the metadata).

    Raises:
        PriorError: No usable frame, a trial of the wrong shape, or a task the feature map
            does not know.
    """
    from rhubm_qp._plumbing.version import __version__

    features = PriorFeatures() if features is None else features
    xs, ys, gs = [], [], []
    for tr in trials:
        rows = trial_rows(tr, features, stride)
        if rows is None:
            continue
        xs.append(rows[0])
        ys.append(rows[1])
        gs.extend([tr.participant] * rows[0].shape[0])
    if not xs:
        raise PriorError("no usable training frame")
    x_all, y_all = np.vstack(xs), np.vstack(ys)
    t0 = time.perf_counter()
    regressor, cv = fit_rbf_ridge(
        x_all,
        y_all,
        gs,
        gammas=gammas,
        lams=lams,
        n_centres=n_centres,
        score_columns=ARM_COLUMNS,
        seed=seed,
    )
    seconds = time.perf_counter() - t0
    participants = tuple(dict.fromkeys(gs))
    metadata = {
        "package_version": __version__,
        "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "regressor": "rbf-ridge/1",
        "hyperparameters": {
            "gamma": cv.gamma,
            "lam": cv.lam,
            "n_centres": int(regressor.centres.shape[0]),
            "stride": int(stride),
            "seed": int(seed),
        },
        "cv": {
            "gammas": list(cv.gammas),
            "lams": list(cv.lams),
            "scores_deg": np.rad2deg(cv.scores).round(4).tolist(),
            "groups": list(cv.groups),
        },
        "frames": int(x_all.shape[0]),
        "training_seconds": round(seconds, 2),
        "targets": list(TARGETS),
        "command": command,
    }
    return PosturePrior(features, regressor, participants, metadata), cv


def save_prior(prior: PosturePrior, path: Any) -> None:
    """Write ``prior`` to ``path`` (``.npz``; format: :mod:`rhubm_qp.prior.io`)."""
    from rhubm_qp._plumbing.version import __version__

    meta = {
        "package_version": __version__,
        "participants": list(prior.participants),
        "features": prior.features.to_dict(),
        "targets": list(TARGETS),
        "regressor": {
            "kind": "rbf-ridge/1",
            "gamma": float(prior.regressor.gamma),
            "lam": float(prior.regressor.lam),
        },
        "metadata": dict(prior.metadata),
        "ik": dict(prior.ik),
    }
    arrays = {
        "centres": prior.regressor.centres,
        "coef": prior.regressor.coef,
        "mean": prior.regressor.mean,
    }
    if prior.lookup is not None:
        meta["lookup"] = prior.lookup.meta()
        arrays.update(prior.lookup.arrays())
    write_prior_file(path, meta, arrays)


def load_prior(path: Any) -> PosturePrior:
    """Read a prior written by :func:`save_prior`.

    Raises:
        PriorError: Missing file, not a prior file, a newer format, or inconsistent arrays.
    """
    meta, arrays = read_prior_file(path)
    p = Path(path)
    if list(meta.get("targets", [])) != list(TARGETS):
        raise PriorError(f"targets {meta.get('targets')} differ from {list(TARGETS)}", p)
    try:
        reg = meta["regressor"]
        regressor = RBFRidge(
            arrays["centres"],
            float(reg["gamma"]),
            arrays["coef"],
            arrays["mean"],
            float(reg["lam"]),
        )
        lookup = None
        if "lookup" in meta and "lookup_q" in arrays and "lookup_subjects" in arrays:
            lookup = LookupTable.from_file(meta["lookup"], arrays)
        return PosturePrior(
            PriorFeatures.from_dict(meta["features"]),
            regressor,
            tuple(str(v) for v in meta["participants"]),
            dict(meta.get("metadata", {})),
            dict(meta.get("ik", {})),
            lookup,
        )
    except PriorError as err:
        raise PriorError(str(err), p) from None
    except (KeyError, TypeError, ValueError) as err:
        raise PriorError(f"inconsistent posture-prior file ({err!r})", p) from None
