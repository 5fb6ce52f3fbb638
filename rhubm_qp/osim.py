"""The subject-specific chain as an OpenSim model (``.osim`` XML, OpenSim 4.x format).

Built from the public API of :class:`~rhubm_qp.model.UpperBodyModel` only (``joint_names``,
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
from typing import TYPE_CHECKING
from xml.sax.saxutils import escape

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.exceptions import ConventionError

if TYPE_CHECKING:
    from rhubm_qp.model import UpperBodyModel

Array = NDArray[np.float64]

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


@dataclass(frozen=True)
class _Stage:
    """One OpenSim joint and its child body."""

    body: str
    joint: str
    indices: tuple[int, ...]  # model joint indices, chain order
    axes: Array  # (k, 3) positive joint axes at q = 0 (base = ground = body frames)
    origin: Array  # (3,) joint centre at q = 0, the child body's origin


def _fmt(values: Sequence[float] | Array | float) -> str:
    return " ".join(f"{float(v):.17g}" for v in np.atleast_1d(np.asarray(values, float)))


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


def _stages(model: UpperBodyModel) -> list[_Stage]:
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


def _complement(axes: Array) -> list[Array]:
    """Unit axes completing ``axes`` (k, 3) to three independent ones."""
    basis = [a / np.linalg.norm(a) for a in axes]
    for e in np.eye(3):
        if len(basis) == 3:
            break
        v = e - sum((e @ b) * b for b in basis)
        if np.linalg.norm(v) > 1e-6:
            basis.append(v / np.linalg.norm(v))
    return basis[len(axes) :]


def _transform_axis(name: str, axis: Array, coordinate: str | None) -> list[str]:
    function = (
        '<LinearFunction name="function"><coefficients>1 0</coefficients></LinearFunction>'
        if coordinate
        else '<Constant name="function"><value>0</value></Constant>'
    )
    return [
        f'<TransformAxis name="{name}">',
        f"  <coordinates>{coordinate or ''}</coordinates>",
        f"  <axis>{_fmt(axis)}</axis>",
        f"  {function}",
        "</TransformAxis>",
    ]


def _euler_xyz(rot: Array) -> Array:
    """Body-fixed X-Y-Z angles [rad] of ``R = Rx(a) Ry(b) Rz(c)`` (OpenSim's frame
    ``orientation``); at gimbal lock (``cos b = 0``) ``c = 0``."""
    b = np.arcsin(np.clip(rot[0, 2], -1.0, 1.0))
    if np.hypot(rot[0, 0], rot[0, 1]) < 1e-12:
        return np.array([np.arctan2(rot[2, 1], rot[1, 1]), b, 0.0])
    return np.array([np.arctan2(-rot[1, 2], rot[2, 2]), b, np.arctan2(-rot[0, 1], rot[0, 0])])


def _offset_frame(name: str, parent: str, translation: Array, rotation: Array) -> list[str]:
    return [
        f'<PhysicalOffsetFrame name="{name}">',
        f"  <socket_parent>{parent}</socket_parent>",
        f"  <translation>{_fmt(translation)}</translation>",
        f"  <orientation>{_fmt(_euler_xyz(rotation))}</orientation>",
        "</PhysicalOffsetFrame>",
    ]


def _aligning_y(direction: Array) -> Array:
    """A rotation taking +y onto ``direction`` (OpenSim cylinders lie along their frame's y)."""
    y = direction / np.linalg.norm(direction)
    helper = np.array([1.0, 0.0, 0.0]) if abs(y[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
    x = np.cross(y, helper)
    x /= np.linalg.norm(x)
    return np.column_stack([x, y, np.cross(x, y)])


def _geometry_frame(
    name: str, start: Array, end: Array, radius_fraction: float, color: str
) -> list[str]:
    """A cylinder from ``start`` to ``end`` (body coordinates [m]) on its own offset frame."""
    length = float(np.linalg.norm(end - start))
    lines = _offset_frame(name, "..", (start + end) / 2.0, _aligning_y(end - start))[:-1]
    lines += [
        "  <attached_geometry>",
        f'    <Cylinder name="{name}_geometry">',
        "      <socket_frame>..</socket_frame>",
        f"      <Appearance><color>{color}</color></Appearance>",
        f"      <radius>{radius_fraction * length:.17g}</radius>",
        f"      <half_height>{length / 2.0:.17g}</half_height>",
        "    </Cylinder>",
        "  </attached_geometry>",
        "</PhysicalOffsetFrame>",
    ]
    return lines


def _sticks(model: UpperBodyModel) -> dict[str, list[tuple[str, Array, Array, float]]]:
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


def build_osim(model: UpperBodyModel, name: str | None = None) -> str:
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
    body_of_joint = {i: s.body for s in stages for i in s.indices}
    origin_of = {s.body: s.origin for s in stages}
    origin_of["ground"] = np.zeros(3)

    # masses: DH body k moves with joints 1..k, i.e. it is the body of joint k (index k - 1)
    frames0 = np.asarray(model.frames(zero), float)
    inertial: dict[str, tuple[float, Array, Array]] = {}
    for dh_body, mass, com, inertia in model.segment_inertials():
        stage = next((s for s in stages if s.indices[-1] == dh_body - 1), None)
        if stage is None:
            raise ConventionError(f"model.osim: no OpenSim body for DH body {dh_body}")
        rot, pos = frames0[dh_body, :3, :3], frames0[dh_body, :3, 3]
        com_body = rot @ np.asarray(com, float) + pos - stage.origin
        tensor = rot @ np.diag(np.asarray(inertia, float)) @ rot.T
        inertial[stage.body] = (float(mass), com_body, tensor)

    sticks = _sticks(model)
    hand = np.asarray(model.hand_pose(zero), float)
    hand_body = body_of_joint[len(model.joint_names) - 1]
    hand_length = float(np.linalg.norm(hand[:3, 3] - origin_of[hand_body]))

    out = [
        '<?xml version="1.0" encoding="UTF-8" ?>',
        '<OpenSimDocument Version="40600">',
        f'<Model name="{escape(label)}">',
        "<credits>rhubm-qp: the subject-specific 10-joint RHUBM chain (rhubm_qp.osim). "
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
        six = [tensor[0, 0], tensor[1, 1], tensor[2, 2], tensor[0, 1], tensor[0, 2], tensor[1, 2]]
        out += [
            f'<Body name="{stage.body}">',
            f"  <mass>{mass:.17g}</mass>",
            f"  <mass_center>{_fmt(com)}</mass_center>",
            f"  <inertia>{_fmt(six)}</inertia>",
            "  <components>",
        ]
        parts: list[str] = []
        for stick, start, end, fraction in sticks.get(stage.body, []):
            parts += _geometry_frame(
                stick, start - stage.origin, end - stage.origin, fraction, "0.8 0.7 0.55"
            )
        if stage.body == hand_body:
            parts += _offset_frame("palm", "..", hand[:3, 3] - stage.origin, hand[:3, :3])[:-1]
            half = np.array(HAND_BOX) * hand_length
            parts += [
                "  <attached_geometry>",
                '    <Brick name="palm_geometry">',
                "      <socket_frame>..</socket_frame>",
                "      <Appearance><color>0.9 0.6 0.45</color></Appearance>",
                f"      <half_lengths>{_fmt(half)}</half_lengths>",
                "    </Brick>",
                "  </attached_geometry>",
                "</PhysicalOffsetFrame>",
            ]
        out += ["    " + line for line in parts]
        out += ["  </components>", "</Body>"]
    out += ["</objects>", "</BodySet>", '<JointSet name="jointset">', "<objects>"]
    parent = "ground"
    for stage in stages:
        parent_path = "/ground" if parent == "ground" else f"/bodyset/{parent}"
        coords = [model.joint_names[i] for i in stage.indices]
        out += [
            f'<CustomJoint name="{stage.joint}">',
            f"  <socket_parent_frame>{parent}_offset</socket_parent_frame>",
            f"  <socket_child_frame>{stage.body}_offset</socket_child_frame>",
            "  <coordinates>",
        ]
        for i in stage.indices:
            out += [
                f'    <Coordinate name="{model.joint_names[i]}">',
                # the anatomical zero, or the nearest limit: OpenSim refuses a default outside
                # the range once a coordinate is clamped
                f"      <default_value>{min(max(0.0, model.lower[i]), model.upper[i]):.17g}"
                "</default_value>",
                f"      <range>{_fmt([model.lower[i], model.upper[i]])}</range>",
                "      <clamped>false</clamped>",
                "      <locked>false</locked>",
                "    </Coordinate>",
            ]
        out += ["  </coordinates>", "  <frames>"]
        translation = stage.origin - origin_of[parent]
        for frame in (
            _offset_frame(f"{parent}_offset", parent_path, translation, np.eye(3)),
            _offset_frame(f"{stage.body}_offset", f"/bodyset/{stage.body}", np.zeros(3), np.eye(3)),
        ):
            out += ["    " + line for line in frame]
        out += ["  </frames>", "  <SpatialTransform>"]
        rotations = [*stage.axes, *_complement(stage.axes)]
        for k, axis in enumerate(rotations):
            coordinate = coords[k] if k < len(coords) else None
            out += ["    " + line for line in _transform_axis(f"rotation{k + 1}", axis, coordinate)]
        for k, axis in enumerate(np.eye(3)):
            out += ["    " + line for line in _transform_axis(f"translation{k + 1}", axis, None)]
        out += ["  </SpatialTransform>", "</CustomJoint>"]
        parent = stage.body
    out += ["</objects>", "</JointSet>", '<MarkerSet name="markerset">', "<objects>"]
    for marker, position in model.landmarks(zero).items():
        body = _marker_body(marker, stages, model)
        out += [
            f'<Marker name="{marker}">',
            f"  <socket_parent_frame>/bodyset/{body}</socket_parent_frame>",
            f"  <location>{_fmt(np.asarray(position) - origin_of[body])}</location>",
            "  <fixed>true</fixed>",
            "</Marker>",
        ]
    out += ["</objects>", "</MarkerSet>", "</Model>", "</OpenSimDocument>", ""]
    return "\n".join(out)


def _marker_body(name: str, stages: Sequence[_Stage], model: UpperBodyModel) -> str:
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
