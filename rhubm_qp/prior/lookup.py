"""The nearest-neighbour lookup: the reference that shows whether an IK adds anything.

For each hand pose, the mean posture of the ``k`` (5) measured frames of the same task whose
hand pose is most alike among the training participants' trials, with no IK at all (the
sketch of ``docs/human_prior.md``). Feature definition ``"palm-base/1"``: the palm centre in
the base frame divided by the arm length (upper arm + forearm) [m/m], and 0.3 times the nine
entries of the hand's rotation matrix, row by row (Euclidean distance). A task the table does
not hold is looked up among all its frames.

The table is stored with the posture prior (:mod:`rhubm_qp.prior.io`): every ``stride``-th
reliable frame of every training trial, as its posture (member ``lookup_q``, int16 in units of
:data:`ANGLE_QUANTUM_DEG`), task and person codes (``lookup_task``, ``lookup_person``) and the
persons' body lengths (``lookup_subjects``, (P, 7) [m, kg]: height, mass, D1, A1, D2, D3, D4);
the features are recomputed from them when the file is read (the hand pose by the person's
model). The data are 100 Hz, low-passed at 10 Hz; on the shipped trials (leave-one-
participant-out, both arms) every 16th frame gave the same 7-arm-joint RMS as every frame
(within 0.6 deg per task and arm, lower on 6 of 8), so the shipped table holds about 3,900
frames in about 60 kB. The quantisation (0.1 deg) is far below the lookup's own error.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.exceptions import PriorError

Array = NDArray[np.float64]

LOOKUP_DEFINITION = "palm-base/1"
#: Weight of the rotation entries (the sketch's).
LOOKUP_ROTATION_WEIGHT = 0.3
#: Neighbours averaged.
LOOKUP_NEIGHBOURS = 5
#: Frames kept per training trial (every stride-th reliable frame; module docstring).
LOOKUP_STRIDE = 16
#: Storage unit of the angles [deg].
ANGLE_QUANTUM_DEG = 0.1
#: The body measurements stored per person (:class:`~rhubm_qp.body.subject.Subject` fields).
SUBJECT_FIELDS = (
    "height",
    "mass",
    "torso_height",
    "shoulder_offset",
    "upper_arm",
    "forearm",
    "hand",
)


def lookup_features(model: Any, hand: Any) -> Array:
    """Features (N, 12) of hand poses (N, 4, 4) [m] of ``model`` (module docstring)."""
    h = np.asarray(hand, dtype=float)
    if h.ndim == 2:
        h = h[None]
    arm = float(model.subject.upper_arm + model.subject.forearm)
    n = h.shape[0]
    out = np.empty((n, 12))
    out[:, :3] = h[:, :3, 3] / arm
    out[:, 3:] = LOOKUP_ROTATION_WEIGHT * h[:, :3, :3].reshape(n, 9)
    return out


@dataclass(frozen=True)
class LookupTable:
    """Training frames to look up (module docstring).

    Attributes:
        features: (M, 12) features of the frames' hand poses.
        q: (M, 10) their measured postures [rad].
        task: (M,) index into ``tasks`` of each frame's task.
        tasks: The task names.
        participants: Who the frames are of.
        stride: Every stride-th reliable frame was kept.
        person: (M,) index into ``subjects`` of each frame's person (and arm).
        subjects: Per person (and arm), the :data:`SUBJECT_FIELDS` [m, kg].
    """

    features: Array
    q: Array
    task: NDArray[np.int_]
    tasks: tuple[str, ...]
    participants: tuple[str, ...] = ()
    stride: int = LOOKUP_STRIDE
    person: NDArray[np.int_] | None = None
    subjects: tuple[tuple[float, ...], ...] = ()
    _trees: dict[int, Any] = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        m = np.shape(self.features)[0]
        if (
            np.shape(self.features) != (m, 12)
            or np.shape(self.q) != (m, 10)
            or np.shape(self.task) != (m,)
            or m == 0
        ):
            raise PriorError(
                f"lookup table: features {np.shape(self.features)}, q {np.shape(self.q)} and "
                f"task {np.shape(self.task)} do not describe the same M > 0 frames"
            )
        if np.any(self.task < 0) or np.any(self.task >= len(self.tasks)):
            raise PriorError("lookup table: a task index outside the task names")

    def _tree(self, code: int) -> tuple[Any, Array]:
        """The k-d tree of one task's frames (code -1: all frames) and their postures."""
        cached = self._trees.get(code)
        if cached is None:
            from scipy.spatial import cKDTree

            rows = np.arange(self.task.size) if code < 0 else np.nonzero(self.task == code)[0]
            cached = (cKDTree(self.features[rows]), self.q[rows])
            self._trees[code] = cached
        return cached

    def predict(
        self, model: Any, hand: Any, task: str | None = None, k: int = LOOKUP_NEIGHBOURS
    ) -> Array:
        """Postures [rad] (N, 10): the mean of the ``k`` nearest frames of ``task`` (all frames
        when the table has no such task, or ``task`` is None)."""
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 1:
            raise PriorError(f"lookup k: expected an integer >= 1, got {k!r}")
        code = self.tasks.index(task) if task in self.tasks else -1
        tree, q = self._tree(code)
        k = int(min(k, q.shape[0]))
        _, nearest = tree.query(lookup_features(model, hand), k=k)
        nearest = np.asarray(nearest).reshape(-1, k)
        return q[nearest].mean(axis=1)

    def arrays(self) -> dict[str, Any]:
        """The members of a prior file (int16, module docstring).

        Raises:
            PriorError: A value outside the int16 range of its units.
        """
        if self.person is None or not self.subjects:
            raise PriorError("lookup table: no persons' lengths to store it with")
        return {
            "lookup_q": _quantised(np.rad2deg(self.q), ANGLE_QUANTUM_DEG, "angles"),
            "lookup_task": self.task.astype(np.int16),
            "lookup_person": self.person.astype(np.int16),
            "lookup_subjects": np.asarray(self.subjects, dtype=float),
        }

    def meta(self) -> dict[str, Any]:
        return {
            "definition": LOOKUP_DEFINITION,
            "tasks": list(self.tasks),
            "participants": list(self.participants),
            "stride": int(self.stride),
            "frames": int(self.task.size),
            "neighbours": LOOKUP_NEIGHBOURS,
        }

    @classmethod
    def from_file(cls, meta: dict[str, Any], arrays: dict[str, Array]) -> LookupTable:
        if meta.get("definition") != LOOKUP_DEFINITION:
            raise PriorError(f"unknown lookup definition {meta.get('definition')!r}")
        from rhubm_qp.body.model import UpperBodyModel
        from rhubm_qp.body.subject import Subject

        q = np.deg2rad(np.asarray(arrays["lookup_q"], float) * ANGLE_QUANTUM_DEG)
        person = np.asarray(arrays["lookup_person"]).astype(int)
        subjects = tuple(tuple(float(v) for v in row) for row in arrays["lookup_subjects"])
        if person.shape != (q.shape[0],) or np.any(person < 0) or np.any(person >= len(subjects)):
            raise PriorError("lookup table: person codes do not match the stored persons")
        features = np.empty((q.shape[0], 12))
        for code, values in enumerate(subjects):
            rows = np.nonzero(person == code)[0]
            if rows.size:
                fields: dict[str, Any] = dict(zip(SUBJECT_FIELDS, values, strict=True))
                model = UpperBodyModel(Subject(**fields))
                features[rows] = lookup_features(model, model.hand_pose(q[rows]))
        return cls(
            features,
            q,
            np.asarray(arrays["lookup_task"]).astype(int),
            tuple(str(t) for t in meta["tasks"]),
            tuple(str(p) for p in meta.get("participants", ())),
            int(meta.get("stride", LOOKUP_STRIDE)),
            person,
            subjects,
        )


def _quantised(values: Array, quantum: float, what: str) -> Any:
    scaled = np.rint(np.asarray(values, float) / quantum)
    if np.abs(scaled).max() > np.iinfo(np.int16).max:
        raise PriorError(f"lookup table: {what} outside the int16 range of their units")
    return scaled.astype(np.int16)


def build_lookup(trials: Iterable[Any], stride: int = LOOKUP_STRIDE) -> LookupTable:
    """A table of every ``stride``-th reliable frame of the trials
    (:class:`~rhubm_qp.prior.TrainingTrial` s with a ``task``).

    Raises:
        PriorError: A trial without a task, or no usable frame.
    """
    feats: list[Array] = []
    qs: list[Array] = []
    codes: list[int] = []
    persons: list[int] = []
    tasks: list[str] = []
    people: list[str] = []
    subjects: list[tuple[float, ...]] = []
    for tr in trials:
        if tr.task is None:
            raise PriorError(f"{tr.participant}: a lookup table needs each trial's task")
        q = np.asarray(tr.q, dtype=float)
        keep = np.ones(q.shape[0], bool) if tr.valid is None else np.asarray(tr.valid, bool)
        keep &= np.all(np.isfinite(q), axis=1)
        idx = np.nonzero(keep)[0][:: max(1, int(stride))]
        if idx.size == 0:
            continue
        if tr.task not in tasks:
            tasks.append(str(tr.task))
        if tr.participant not in people:
            people.append(str(tr.participant))
        subject = tuple(float(getattr(tr.model.subject, f)) for f in SUBJECT_FIELDS)
        if subject not in subjects:
            subjects.append(subject)
        feats.append(lookup_features(tr.model, tr.model.hand_pose(q[idx])))
        qs.append(q[idx])
        codes.extend([tasks.index(str(tr.task))] * idx.size)
        persons.extend([subjects.index(subject)] * idx.size)
    if not feats:
        raise PriorError("no usable frame for the lookup table")
    return LookupTable(
        np.vstack(feats),
        np.vstack(qs),
        np.asarray(codes, dtype=int),
        tuple(tasks),
        tuple(people),
        int(stride),
        np.asarray(persons, dtype=int),
        tuple(subjects),
    )


__all__ = [
    "ANGLE_QUANTUM_DEG",
    "LOOKUP_DEFINITION",
    "LOOKUP_NEIGHBOURS",
    "LOOKUP_ROTATION_WEIGHT",
    "LOOKUP_STRIDE",
    "SUBJECT_FIELDS",
    "LookupTable",
    "build_lookup",
    "lookup_features",
]
