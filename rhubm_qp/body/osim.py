"""The subject-specific chain as an OpenSim model (``.osim`` XML, OpenSim 4.x format).

Built from the public API of :class:`~rhubm_qp.body.model.UpperBodyModel` only (``joint_names``,
``lower``/``upper``, ``joint_axes``, ``landmarks``, ``hand_pose``, ``frames`` and
``segment_inertials`` at ``q = 0``), so that it follows the model whatever its internals.

**Kinematics, exactly.** A serial chain of revolute joints is a product of exponentials: with
every joint axis ``u_i`` through ``p_i`` taken at ``q = 0``, a segment's pose is
``exp(xi_1 q_1) ... exp(xi_k q_k) T_k(0)``. Each OpenSim body frame is placed so that it
coincides in orientation with ground (= the model's base frame: x forward, y up, z right) at
``q = 0``, its origin at its joint centre; each joint is a ``CustomJoint`` whose
``SpatialTransform`` rotations are the model's positive joint axes (body-fixed, applied in chain
order, OpenSim's convention), with identity parent/child offset orientations. The composition is
then the same product, and a coordinate's value is the model's ``q_i`` [rad] with the same sign.

**Joints and bodies.** Anatomical segments group the joints: ``lumbar`` (torso, joints 1-3),
``shoulder`` (humerus, 4-6), ``elbow`` (ulna, 7), ``radioulnar`` (radius, 8), ``wrist``
(hand, 9-10). A ``CustomJoint`` needs independent axes meeting in one point, so a segment whose
axes do not (the shoulder's Y-X-Y: plane of elevation and axial rotation share the vertical at
``q = 0``) is split, from its distal end, into a massless intermediate body and joint named
``<segment>_1`` (``humerus_1``, joint ``shoulder_1``: the plane of elevation), as OpenSim's own
shoulder models do.

**Bodies** carry the masses, centres of mass and inertias of ``model.segment_inertials()``
(rotated into the body frames); ``ulna`` and the intermediate bodies are massless (the forearm's
mass rides on the radius, as in the model). Each segment has a cylinder between its joint
centres (sized from the segment lengths) and the hand a flat box, so the GUI shows the arm and
its pronation.

**Coordinates** are named by ``model.joint_names``, in radians, with the model's limits as
ranges and ``clamped = false``: a motion outside the limits (measured motion is not bound by
them) plays back as written instead of being moved onto a bound. Their default is 0 (the
anatomical posture) or, where the limits exclude it, the nearest limit (OpenSim refuses a
default outside the range of a clamped coordinate). **Markers** ``shoulder``,
``elbow``, ``wrist``, ``hand`` sit at ``model.landmarks``; the frame ``/bodyset/hand/palm`` is
``model.hand_pose``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol
from xml.sax.saxutils import escape

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body import osim_xml as elements
from rhubm_qp.exceptions import ConventionError

if TYPE_CHECKING:
    from rhubm_qp.body.subject import Subject

Array = NDArray[np.float64]


class ChainModel(Protocol):
    """What the export reads of a model (:class:`~rhubm_qp.body.model.UpperBodyModel` has it
    all): this module sits below the model, which calls it from ``model.osim()``."""

    @property
    def joint_names(self) -> Sequence[str]: ...

    @property
    def subject(self) -> Subject: ...

    @property
    def lower(self) -> Array: ...

    @property
    def upper(self) -> Array: ...

    def joint_axes(self, q: Any) -> tuple[Array, Array]: ...

    def landmarks(self, q: Any) -> dict[str, Array]: ...

    def hand_pose(self, q: Any) -> Array: ...

    def frames(self, q: Any) -> Array: ...

    def segment_inertials(self) -> Sequence[tuple[int, float, Array, Array]]: ...


#: (body, joint, joint names of the model) per anatomical segment, proximal to distal.
SEGMENTS: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("torso", "lumbar", ("torso_lateral_flexion", "torso_flexion", "torso_rotation")),
    (
        "humerus",
        "shoulder",
        ("shoulder_horizontal_flexion", "shoulder_abduction", "shoulder_rotation"),
    ),
    ("ulna", "elbow", ("elbow_flexion",)),
    ("radius", "radioulnar", ("forearm_pronation",)),
    ("hand", "wrist", ("wrist_flexion", "wrist_deviation")),
)
#: Lines closer than this [m] count as meeting in one point.
INTERSECTION_TOL = 1e-9
#: Cylinder radius as a fraction of the segment length, per stick.
STICK_RADIUS = {"torso": 0.15, "shoulder_girdle": 0.1, "humerus": 0.08, "radius": 0.08}
#: Half-size of the hand box as fractions of the hand length (palmar, proximal, lateral).
HAND_BOX = (0.15, 0.75, 0.45)
BONE, SKIN = "0.8 0.7 0.55", "0.9 0.6 0.45"


@dataclass(frozen=True)
class _Stage:
    """One OpenSim joint and its child body."""

    body: str
    joint: str
    indices: tuple[int, ...]  # model joint indices, chain order
    axes: Array  # (k, 3) positive joint axes at q = 0 (base = ground = body frames)
    origin: Array  # (3,) joint centre at q = 0, the child body's origin


def _meeting_point(axes: Array, points: Array) -> tuple[Array, float]:
    """Least-squares point of the lines (points[i] + t axes[i]) and its largest distance."""
    proj = np.eye(3)[None] - axes[:, :, None] * axes[:, None, :]
    point = np.linalg.lstsq(proj.sum(0), np.einsum("kij,kj->i", proj, points), rcond=None)[0]
    dist = np.linalg.norm(np.einsum("kij,kj->ki", proj, point[None] - points), axis=1)
    return point, float(dist.max())


def _fits(axes: Array, points: Array) -> bool:
    """One CustomJoint can hold these axes: independent and meeting in one point."""
    if axes.shape[0] == 1:
        return True
    if np.linalg.svd(axes, compute_uv=False)[-1] < 1e-6:
        return False
    return _meeting_point(axes, points)[1] < INTERSECTION_TOL


def _stages(model: ChainModel) -> list[_Stage]:
    names = tuple(model.joint_names)
    expected = tuple(n for _, _, joints in SEGMENTS for n in joints)
    if names != expected:
        raise ConventionError(
            f"model.osim: the joint names {list(names)} do not match the segments the OpenSim "
            f"export knows ({list(expected)})"
        )
    axes, points = (np.asarray(a, float) for a in model.joint_axes(np.zeros(len(names))))
    stages: list[_Stage] = []
    parent_origin = np.zeros(3)
    start = 0
    for body, joint, joints in SEGMENTS:
        idx = list(range(start, start + len(joints)))
        start += len(joints)
        groups: list[list[int]] = []
        while idx:  # from the distal end: the anatomical body keeps as many axes as it can
            group = [idx.pop()]
            while idx and _fits(axes[[idx[-1], *group]], points[[idx[-1], *group]]):
                group.insert(0, idx.pop())
            groups.insert(0, group)
        for k, group in enumerate(groups):
            last = k == len(groups) - 1
            if len(group) == 1:  # the point of the axis nearest the parent's origin
                u, p = axes[group[0]], points[group[0]]
                origin = p + u * float(u @ (parent_origin - p))
            else:
                origin = _meeting_point(axes[group], points[group])[0]
            stages.append(
                _Stage(
                    body=body if last else f"{body}_{k + 1}",
                    joint=joint if last else f"{joint}_{k + 1}",
                    indices=tuple(group),
                    axes=axes[group],
                    origin=origin,
                )
            )
            parent_origin = origin
    return stages


def _sticks(model: ChainModel) -> dict[str, list[tuple[str, Array, Array, float]]]:
    """Cylinders (name, start, end [m, ground at q = 0], radius fraction) per body."""
    marks = model.landmarks(np.zeros(len(model.joint_names)))
    top = np.array([0.0, marks["shoulder"][1], 0.0])  # the torso's top, above the base
    return {
        "torso": [
            ("torso", np.zeros(3), top, STICK_RADIUS["torso"]),
            ("shoulder_girdle", top, marks["shoulder"], STICK_RADIUS["shoulder_girdle"]),
        ],
        "humerus": [("humerus", marks["shoulder"], marks["elbow"], STICK_RADIUS["humerus"])],
        "radius": [("forearm", marks["elbow"], marks["wrist"], STICK_RADIUS["radius"])],
    }


def build_osim(model: ChainModel, name: str | None = None) -> str:
    """The ``.osim`` XML text of ``model`` (see the module docstring).

    Args:
        model: The model.
        name: The OpenSim model's name (default ``rhubm_<subject name>``).

    Raises:
        ConventionError: The model's joints are not the 10 this export knows.
    """
    subject = model.subject
    label = name or f"rhubm_{subject.name or 'subject'}"
    zero = np.zeros(len(model.joint_names))
    stages = _stages(model)
    origin_of = {s.body: s.origin for s in stages}
    origin_of["ground"] = np.zeros(3)
    inertial = _inertials(model, stages)
    sticks = _sticks(model)
    hand = np.asarray(model.hand_pose(zero), float)
    hand_stage = stages[-1]
    hand_length = float(np.linalg.norm(hand[:3, 3] - hand_stage.origin))

    out = [
        '<?xml version="1.0" encoding="UTF-8" ?>',
        '<OpenSimDocument Version="40600">',
        f'<Model name="{escape(label)}">',
        "<credits>rhubm-qp: the subject-specific 10-joint RHUBM chain (rhubm_qp.body.osim). "
        "Ground is the model's base frame (x forward, y up, z right); coordinates are the "
        "model's joint angles q [rad], unclamped.</credits>",
        f"<publications>Subject {escape(subject.name or 'unnamed')}: height "
        f"{subject.height:.3f} m, mass {subject.mass:.1f} kg.</publications>",
        "<length_units>meters</length_units>",
        "<force_units>N</force_units>",
        "<gravity>0 -9.8066499999999994 0</gravity>",
        '<BodySet name="bodyset">',
        "<objects>",
    ]
    for stage in stages:
        mass, com, tensor = inertial.get(stage.body, (0.0, np.zeros(3), np.zeros((3, 3))))
        parts: list[str] = []
        for stick, start, end, fraction in sticks.get(stage.body, []):
            radius = fraction * float(np.linalg.norm(end - start))
            parts += elements.cylinder_frame(
                stick, start - stage.origin, end - stage.origin, radius, BONE
            )
        if stage is hand_stage:  # the palm frame, with a flat box showing the hand's turn
            half = np.array(HAND_BOX) * hand_length
            parts += elements.brick_frame(
                "palm", hand[:3, 3] - stage.origin, hand[:3, :3], half, SKIN
            )
        out += elements.body(stage.body, mass, com, tensor, parts)
    out += ["</objects>", "</BodySet>", '<JointSet name="jointset">', "<objects>"]
    parent = "ground"
    for stage in stages:
        names = [model.joint_names[i] for i in stage.indices]
        coordinates = [
            # the anatomical zero, or the nearest limit: OpenSim refuses a default outside
            # the range once a coordinate is clamped
            elements.coordinate(
                model.joint_names[i],
                model.lower[i],
                model.upper[i],
                min(max(0.0, model.lower[i]), model.upper[i]),
            )
            for i in stage.indices
        ]
        translation = stage.origin - origin_of[parent]
        out += elements.custom_joint(
            stage.joint, parent, stage.body, translation, stage.axes, coordinates, names
        )
        parent = stage.body
    out += ["</objects>", "</JointSet>", '<MarkerSet name="markerset">', "<objects>"]
    for marker, position in model.landmarks(zero).items():
        body = _marker_body(marker, stages, model)
        out += elements.marker(marker, body, np.asarray(position) - origin_of[body])
    out += ["</objects>", "</MarkerSet>", "</Model>", "</OpenSimDocument>", ""]
    return "\n".join(out)


def _inertials(
    model: ChainModel, stages: Sequence[_Stage]
) -> dict[str, tuple[float, Array, Array]]:
    """Mass [kg], COM [m] and inertia tensor about it [kg m^2] per OpenSim body (body frame).

    DH body k moves with joints 1..k: it is the body of the stage ending with joint k.
    """
    frames0 = np.asarray(model.frames(np.zeros(len(model.joint_names))), float)
    out: dict[str, tuple[float, Array, Array]] = {}
    for dh_body, mass, com, inertia in model.segment_inertials():
        stage = next((s for s in stages if s.indices[-1] == dh_body - 1), None)
        if stage is None:
            raise ConventionError(f"model.osim: no OpenSim body for DH body {dh_body}")
        rot, pos = frames0[dh_body, :3, :3], frames0[dh_body, :3, 3]
        com_body = rot @ np.asarray(com, float) + pos - stage.origin
        tensor = rot @ np.diag(np.asarray(inertia, float)) @ rot.T
        out[stage.body] = (float(mass), com_body, tensor)
    return out


def _marker_body(name: str, stages: Sequence[_Stage], model: ChainModel) -> str:
    """The body of the most distal joint that moves landmark ``name`` (ground if none).

    Tested on the model itself: turning joint j alone by 0.5 rad moves the landmark or not. A
    later joint of the same stage does not move it (it lies on that axis), so the stage's
    composite rotation about its centre carries it exactly.
    """
    n = len(model.joint_names)
    still = np.asarray(model.landmarks(np.zeros(n))[name], float)
    turned = np.asarray(model.landmarks(0.5 * np.eye(n))[name], float)
    moved = np.linalg.norm(turned - still, axis=1) > INTERSECTION_TOL
    body = "ground"
    for stage in stages:
        if moved[list(stage.indices)].any():
            body = stage.body
    return body
