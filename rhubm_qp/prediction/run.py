"""Predict a person's arm motion from a hand path: :func:`predict` (``rhubm-qp predict``).

No measurement of the arm is needed: the person is a :class:`~rhubm_qp.Subject` (height and
mass, plus any measured lengths), the hand path a :class:`~rhubm_qp.prediction.hand_input.HandPath`
in the base frame, and the posture comes from a method (``qp_human`` by default: the learned
posture prior in the hand task's null space, with anatomical and speed limits).

1. **The arm.** A left hand is mirrored into the right-arm model
   (:meth:`HandPath.mirrored`), as the data sets do, so the angles have the same anatomical
   sense as a right arm's; the achieved hand is mirrored back (the result's
   :attr:`Prediction.hand_achieved` is in the frame the path was given in).
2. **Reach** (:mod:`rhubm_qp.prediction.reach`): a frame beyond the arm's reach raises
   :class:`~rhubm_qp.exceptions.UnreachableHandError` naming the first one and by how much,
   unless ``allow_unreachable``: then it is tracked as close as the method gets and flagged
   (:attr:`Prediction.unreachable`).
3. **Position-only** (no orientation): the orientation is estimated from the prior file's
   lookup table and tracked as the target (:mod:`rhubm_qp.prior.orientation`, where the
   alternatives and their LOPO numbers are). ``orientation="free"`` instead keeps only the
   hand task's three position rows (:mod:`rhubm_qp.ik.cold_start`: the tracker
   then ignores the orientation error, ``tracks_orientation = False``), the prior's features
   seeing the estimate; a prior without a lookup table falls back to that, with the fixed
   point ``R <- R(q*(p, R))`` of the prior's own posture
   (:func:`~rhubm_qp.ik.cold_start.estimate_orientation`) as its
   features' orientation. A method without a hand task of that kind (the closed forms LN,
   WLN...) always tracks the estimate. A known orientation at the first frame
   (``start_orientation``, ``--start-orientation``: a resting pose) turns the estimate by one
   constant hand-frame rotation (:func:`anchor_orientation`), since most of its error is the
   person's own, constant through a movement.
4. **The start posture** is the prior's for the first frame, ``prior.predict(model,
   hand[:1])``, moved onto the first hand pose by the method itself without its per-frame
   speed limits (a predicted posture is not a measured one: it may be further from that pose
   than one frame's change allows), unless ``start`` gives one (then used as it is, like the
   measured start of ``evaluate``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.exceptions import RhubmError, UnreachableHandError
from rhubm_qp.prediction.hand_input import MIRROR, HandPath, hand_path, read_hand_csv
from rhubm_qp.prediction.reach import ReachCheck, check_reach

Array = NDArray[np.float64]

#: The five length options and the Subject fields they set.
LENGTH_OPTIONS = {
    "upper_arm": "upper_arm",
    "forearm": "forearm",
    "hand_length": "hand",
    "shoulder_width": "shoulder_offset",
    "torso_height": "torso_height",
}


@dataclass(frozen=True, eq=False)
class Prediction:
    """A prediction: the tracked result and what it was made from.

    Attributes:
        result: The :class:`~rhubm_qp.TrackResult` (right-arm model's angles [rad]).
        time: (N,) [s].
        hand: The hand path as given (base frame; a left hand not mirrored).
        targets: (N, 4, 4) what was tracked (right-arm model; the estimated orientation of a
            position-only path).
        model: The (right-arm) model of the person.
        side: ``"R"`` or ``"L"``.
        method: The method's text.
        start: The start posture [rad] (10,) and ``start_source`` where it came from.
        reach: The :class:`~rhubm_qp.prediction.reach.ReachCheck`.
        prior_source: The prior file (``"shipped"`` for the package's).
        notes: What was estimated or replaced.
        length_sources: Per length field, "given" or how it was estimated.
        task: The task name given (schedules, the position-only orientation), or None.
    """

    result: Any
    time: Array
    hand: HandPath
    targets: Array
    model: Any
    side: str
    method: str
    start: Array
    start_source: str
    reach: ReachCheck
    prior_source: str
    notes: tuple[str, ...] = field(default=())
    length_sources: dict[str, str] = field(default_factory=dict)
    task: str | None = None

    @property
    def q(self) -> Array:
        """(N, 10) predicted joint angles [rad]."""
        return np.asarray(self.result.q)

    @property
    def position_only(self) -> bool:
        return self.hand.position_only

    @property
    def unreachable(self) -> NDArray[np.bool_]:
        """(N,) frames out of reach (tracked as close as possible, flagged)."""
        return self.reach.unreachable

    @property
    def hand_achieved(self) -> Array:
        """(N, 4, 4) the predicted hand pose, in the frame the path was given in."""
        pose = np.asarray(self.model.hand_pose(self.q), float)
        if self.side == "L":
            pose = pose.copy()
            pose[:, :3, :3] = MIRROR @ pose[:, :3, :3] @ MIRROR
            pose[:, :3, 3] = pose[:, :3, 3] @ MIRROR
        return pose

    @property
    def position_error(self) -> Array:
        """(N,) distance [m] of the predicted palm centre from the target."""
        return np.linalg.norm(self.hand_achieved[:, :3, 3] - self.hand.position, axis=1)

    @property
    def angle_error(self) -> Array:
        """(N,) angle [rad] between the predicted and the target hand orientation (NaN for a
        position-only path)."""
        from rhubm_qp.prediction.hand_input import angle_between

        if self.hand.rotation is None:
            return np.full(self.hand.n_frames, np.nan)
        return angle_between(self.hand_achieved[:, :3, :3], self.hand.rotation)


def person(
    subject: Any = None,
    *,
    height: float | None = None,
    mass: float | None = None,
    ratios: str | dict[str, float] = "ue_adl",
    **lengths: float | None,
) -> tuple[Any, dict[str, str]]:
    """The :class:`~rhubm_qp.Subject` and where each length came from.

    The person is ``subject`` (a Subject, whose measured lengths count as given, or a ``.toml``
    file, :func:`read_subject_toml`), else ``height`` [m] and ``mass`` [kg] (which also override
    the subject's). The length options (:data:`LENGTH_OPTIONS`; ``shoulder_width`` is the
    distance between the two shoulder centres, half of it the model's shoulder offset) replace
    its lengths. A length given by none of them is ``ratios[field] x height``
    (:mod:`rhubm_qp.body.stature`: ``"ue_adl"``, learned from the shipped people, by
    default; ``"winter"`` the Subject's own).

    Raises:
        InvalidSubjectError: No height or mass, an unknown option, a bad value.
    """
    from rhubm_qp.body.stature import ratio_table
    from rhubm_qp.body.subject import LENGTH_FIELDS, Subject
    from rhubm_qp.exceptions import InvalidSubjectError

    unknown = set(lengths) - set(LENGTH_OPTIONS)
    if unknown:
        raise InvalidSubjectError(sorted(unknown)[0], f"expected one of {sorted(LENGTH_OPTIONS)}")
    values: dict[str, Any] = {}
    name = ""
    if isinstance(subject, Subject):
        values = {"height": subject.height, "mass": subject.mass}
        values.update({f: getattr(subject, f) for f in subject.measured})
        name = subject.name
    elif subject is not None:
        values = read_subject_toml(subject)
        name = str(values.pop("name", ""))
    if height is not None:
        values["height"] = height
    if mass is not None:
        values["mass"] = mass
    for option, value in lengths.items():
        if value is not None:
            field_name = LENGTH_OPTIONS[option]
            values[field_name] = value / 2.0 if option == "shoulder_width" else value
    for key in ("height", "mass"):
        if key not in values:
            raise InvalidSubjectError(
                key, "the person needs --height M and --mass KG (or --subject FILE.toml)"
            )
    table = ratio_table(ratios)
    label = ratios if isinstance(ratios, str) else "given"
    sources = {f: "given" for f in LENGTH_FIELDS if f in values}
    probe = Subject(values["height"], values["mass"])  # checks height and mass first
    for f in LENGTH_FIELDS:
        if f not in values:
            values[f] = table[f] * probe.height
            sources[f] = f"estimated from the height ({label} ratios)"
    return Subject(name=name, **values), sources


def read_subject_toml(path: str | Path) -> dict[str, Any]:
    """The values of a person's TOML file: ``height``, ``mass`` and any of ``torso_height``,
    ``shoulder_offset``, ``upper_arm``, ``forearm``, ``hand`` [m, kg], ``name`` (optionally
    under a ``[subject]`` table).

    Raises:
        InvalidSubjectError: The file cannot be read, a key is unknown or a value is bad.
    """
    import sys

    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover - Python 3.10
        import tomli as tomllib

    from rhubm_qp.body.subject import LENGTH_FIELDS
    from rhubm_qp.exceptions import InvalidSubjectError

    try:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise InvalidSubjectError("subject", f"{path}: cannot be read ({exc})") from None
    data = data.get("subject", data)
    allowed = {"height", "mass", "name", *LENGTH_FIELDS}
    bad = sorted(set(data) - allowed)
    if bad:
        raise InvalidSubjectError(bad[0], f"{path}: unknown key; expected {sorted(allowed)}")
    for key, value in data.items():
        if key != "name" and (isinstance(value, bool) or not isinstance(value, int | float)):
            raise InvalidSubjectError(key, f"{path}: expected a number, got {value!r}")
    return dict(data)


def _as_path(hand: Any, time: Any) -> HandPath:
    if isinstance(hand, HandPath):
        return hand
    if isinstance(hand, str | Path):
        return read_hand_csv(hand)
    arr = np.asarray(hand, dtype=float)
    if time is None:
        raise RhubmError("hand: an array needs time= (N,) [s]")
    if arr.ndim == 3:
        return hand_path(time, arr[:, :3, 3], rotation=arr[:, :3, :3], source="hand")
    return hand_path(time, arr, source="hand")


def _method_object(method: Any, prior: Any, position_only: bool) -> Any:
    """The step method (a prior given to the methods that read one), position-only when asked."""
    from rhubm_qp.evaluate.priors import takes_prior
    from rhubm_qp.evaluate.specs import MethodSpec, parse_methods
    from rhubm_qp.ik import get_method

    if isinstance(method, str):
        specs = parse_methods(method)
        if len(specs) != 1:
            raise RhubmError(f"method: expected one method, got {method!r}")
        spec: MethodSpec = specs[0]
        options = dict(spec.options)
        if prior is not None and takes_prior(spec) and "prior" not in options:
            options["prior"] = prior
        stepper = get_method(spec.method, **options)
    else:
        stepper = get_method(method)
    if not position_only:
        return stepper
    from rhubm_qp.ik.cold_start import position_only_method

    return position_only_method(stepper)


def anchor_orientation(rotation: Array, known: Array) -> tuple[Array, float]:
    """``(rotation @ C, angle of C [rad])``: the estimated hand rotations (N, 3, 3) turned by
    the constant hand-frame rotation ``C = rotation[0]^T known`` that makes the first frame's
    ``known`` (3, 3)."""
    offset = rotation[0].T @ known
    cos = (np.trace(offset) - 1.0) / 2.0
    return rotation @ offset, float(np.arccos(np.clip(cos, -1.0, 1.0)))


def _rotation_of(value: Any, name: str) -> Array:
    """A rotation matrix (3, 3) from a unit quaternion ``(qw, qx, qy, qz)`` (normalised when
    within :data:`~rhubm_qp.prediction.hand_input.QUATERNION_TOLERANCE` of unit norm) or a
    rotation matrix (checked orthonormal with det +1)."""
    from rhubm_qp.prediction.hand_input import QUATERNION_TOLERANCE, quaternion_to_matrix

    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise RhubmError(f"{name}: not finite: {value!r}")
    if arr.shape == (4,):
        norm = float(np.linalg.norm(arr))
        if abs(norm - 1.0) > QUATERNION_TOLERANCE:
            raise RhubmError(
                f"{name}: a quaternion of norm {norm:.4f}, expected a unit quaternion "
                "(qw, qx, qy, qz)"
            )
        return quaternion_to_matrix((arr / norm)[None])[0]
    if arr.shape == (3, 3):
        if not np.allclose(arr.T @ arr, np.eye(3), atol=1e-6) or np.linalg.det(arr) < 0:
            raise RhubmError(f"{name}: not a rotation matrix (orthonormal, det +1)")
        return arr
    raise RhubmError(f"{name}: expected a quaternion (4,) or a rotation (3, 3), got {arr.shape}")


def predict(
    hand: Any,
    subject: Any = None,
    *,
    height: float | None = None,
    mass: float | None = None,
    side: str = "R",
    method: Any = "qp_human",
    prior: Any = None,
    start: Any = None,
    time: Any = None,
    allow_unreachable: bool = False,
    tol_mm: float = 1.0,
    tol_deg: float = 1.0,
    task: str | None = None,
    ratios: str | dict[str, float] = "ue_adl",
    orientation: str = "lookup",
    start_orientation: Any = None,
    **lengths: float | None,
) -> Prediction:
    """Predict the arm motion of a person for a hand path (module docstring).

    Args:
        hand: A :class:`HandPath`, a ``HAND`` CSV file (:mod:`~rhubm_qp.prediction.hand_input`),
            or poses (N, 4, 4) / positions (N, 3) with ``time``; base frame, metres.
        subject: A :class:`~rhubm_qp.Subject` or a ``.toml`` file; else ``height`` [m] and
            ``mass`` [kg]. Length options (``upper_arm``, ``forearm``, ``hand_length``,
            ``shoulder_width``, ``torso_height`` [m]) replace the subject's.
        side: ``"R"`` or ``"L"`` (a left hand in the same base frame, mirrored inside).
        method: Any method (``qp_human`` by default), with options.
        prior: A posture-prior file or :class:`~rhubm_qp.prior.PosturePrior` (None: shipped),
            for the start posture, the position-only orientation and the methods reading one.
        start: The start posture [rad] (10,) of the right-arm model (anatomical sense), or None
            (the prior's for the first frame).
        time: Times [s] when ``hand`` is an array.
        allow_unreachable: Track a path partly out of reach (flagged) instead of refusing it.
        tol_mm, tol_deg: Tracking tolerances.
        task: A task name for the methods that read one (schedules, ``lookup``).
        ratios: The stature ratios of the lengths not given (:mod:`~rhubm_qp.body.
            stature`: ``"ue_adl"`` learned from the shipped people, ``"winter"``, or a dict).
        orientation: Position-only paths: ``"lookup"`` (the orientation estimated from the
            prior's lookup table and tracked, :mod:`~rhubm_qp.prior.orientation`) or
            ``"free"`` (the hand task's orientation rows dropped).
        start_orientation: Position-only paths: the hand's orientation at the first frame,
            if known (a resting pose), as a unit quaternion ``(qw, qx, qy, qz)`` or a rotation
            matrix, in the path's frame (a left hand's as in the ``HAND`` CSV). The estimate of
            every frame is turned by the one hand-frame rotation that makes it this at the
            first frame (:func:`anchor_orientation`): most of the estimate's error is the
            person's own way of holding the hand, constant through a movement
            (docs, *Where position-only stops*).

    Raises:
        UnreachableHandError: A frame out of reach and not ``allow_unreachable``.
        InvalidSubjectError, DataFormatError, MethodError, TrackingError: Bad input.
    """
    from rhubm_qp.body.model import UpperBodyModel
    from rhubm_qp.ik import track
    from rhubm_qp.ik.human import load_method_prior

    side = str(side).upper()
    if side not in ("R", "L"):
        raise RhubmError(f"side: expected 'R' or 'L', got {side!r}")
    if orientation not in ("lookup", "free"):
        raise RhubmError(f"orientation: expected 'lookup' or 'free', got {orientation!r}")
    who, sources = person(subject, height=height, mass=mass, ratios=ratios, **lengths)
    model = UpperBodyModel(who)
    path = _as_path(hand, time)
    right = path.mirrored() if side == "L" else path
    loaded = load_method_prior(prior)
    prior_source = "shipped" if prior is None else str(getattr(prior, "source", prior))
    notes: list[str] = []
    free = False
    if right.rotation is None:
        from rhubm_qp.prior.orientation import lookup_orientation

        rotation = lookup_orientation(loaded, model, right.position, right.time, task)
        if rotation is None:  # no lookup table: the prior's own fixed point, left free
            from rhubm_qp.ik.cold_start import estimate_orientation

            rotation = estimate_orientation(loaded, model, right.position)
            free = True
            notes.append(
                "position-only: the prior has no lookup table; the hand orientation is left to "
                "the method's posture terms"
            )
        elif orientation == "free":
            free = True
            notes.append(
                "position-only: the hand orientation is left to the method's posture terms "
                "(orientation='free'; the prior sees the lookup table's estimate)"
            )
        else:
            notes.append(
                "position-only: the hand orientation is estimated from the prior's lookup "
                "table (the mean of the most alike training frames by palm position"
                + (f", of the task {task}" if task in getattr(loaded.lookup, "tasks", ()) else "")
                + ")"
            )
        if start_orientation is not None:
            known = _rotation_of(start_orientation, "start_orientation")
            if side == "L":
                known = MIRROR @ known @ MIRROR
            rotation, turned = anchor_orientation(rotation, known)
            notes.append(
                f"position-only: the estimated orientation turned by {np.rad2deg(turned):.1f} deg "
                "(in the hand frame) to the given start orientation at the first frame"
            )
    else:
        if start_orientation is not None:
            raise RhubmError(
                "start_orientation: only for a position-only path (this one gives the "
                "hand's orientation on every frame)"
            )
        rotation = right.rotation
    targets = right.poses(rotation)
    reach = check_reach(
        model, targets, position_only=right.rotation is None, tolerance=tol_mm / 1000.0
    )
    first = reach.first
    if first is not None:
        count = int(np.count_nonzero(reach.unreachable))
        text = (
            f"{path.source or 'hand'}: frame {first} (t = {path.time[first]:g} s"
            + (f", line {int(path.lines[first])}" if path.lines is not None else "")
            + f") is {reach.excess[first] * 1000:.1f} mm beyond the arm's reach "
            f"({reach.reach:.3f} m from the shoulder to the {reach.point}); {count} of "
            f"{path.n_frames} frames are out of reach"
        )
        if not allow_unreachable:
            raise UnreachableHandError(
                first,
                float(path.time[first]),
                float(reach.excess[first]),
                count,
                text + " (check the units and the lengths, or pass --allow-unreachable)",
            )
        notes.append(text + "; tracked as close as possible and flagged")
    stepper = _method_object(method, prior, free)
    if start is None:  # the prior's posture moved onto the first hand pose, free of speed limits
        from rhubm_qp.ik.cold_start import prior_start

        q0 = prior_start(model, targets, stepper, loaded, tol_mm=tol_mm, tol_deg=tol_deg, task=task)
        start_source = (
            "the posture prior's for the first frame, moved onto its hand pose by the method "
            "without speed limits"
        )
    else:
        q0 = np.asarray(start, dtype=float).reshape(-1)
        start_source = "given"
    result = track(
        model,
        targets,
        q0,
        method=stepper,
        tol_mm=tol_mm,
        tol_deg=tol_deg,
        time=path.time if path.n_frames > 1 else None,
        task=task,
    )
    return Prediction(
        result=result,
        time=path.time,
        hand=path,
        targets=targets,
        model=model,
        side=side,
        method=method if isinstance(method, str) else str(getattr(method, "name", method)),
        start=q0,
        start_source=start_source,
        reach=reach,
        prior_source=prior_source,
        notes=tuple(notes),
        length_sources=sources,
        task=task,
    )


__all__ = [
    "LENGTH_OPTIONS",
    "Prediction",
    "anchor_orientation",
    "person",
    "predict",
    "read_subject_toml",
]
