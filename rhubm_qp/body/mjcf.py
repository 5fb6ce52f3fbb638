"""MJCF generation for :class:`rhubm_qp.body.model.UpperBodyModel` (``model.mjcf()``), from the
chain's geometry record, its joint ranges and its segment inertials."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from rhubm_qp.body.joints import JOINT_NAMES, LANDMARK_FRAME, NUM_JOINTS

if TYPE_CHECKING:
    from rhubm_qp.body.geometry import ChainGeometry
    from rhubm_qp.body.joint_ranges import JointRanges


def _quat(rot: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix: SciPy's ``Rotation.from_matrix``
    then ``as_quat``, bit for bit (the same largest-of-diagonal-and-trace branch, sums and
    normalisation in the same order: checked on 20,000 random rotations), without importing
    ``scipy.spatial`` (0.2 s, in the process writing a report). A matrix that is not
    orthogonal within SciPy's tolerance, or not a rotation, goes to SciPy itself (it
    orthogonalises, or raises)."""
    import math

    m = np.asarray(rot, dtype=float)
    if not (
        m.shape == (3, 3)
        and np.all(np.isclose(m @ m.T, np.eye(3), atol=1e-12))
        and np.linalg.det(m) > 0
    ):
        from scipy.spatial.transform import Rotation

        x, y, z, w = Rotation.from_matrix(rot).as_quat()
        return np.array([w, x, y, z])
    trace = float(m[0, 0] + m[1, 1] + m[2, 2])
    decision = [float(m[0, 0]), float(m[1, 1]), float(m[2, 2]), trace]
    choice = max(range(4), key=lambda i: (decision[i], -i))  # the first largest (argmax)
    q = [0.0] * 4
    if choice != 3:
        i = choice
        j, k = (i + 1) % 3, (i + 2) % 3
        q[i] = float(1 - trace + 2 * m[i, i])
        q[j] = float(m[j, i] + m[i, j])
        q[k] = float(m[k, i] + m[i, k])
        q[3] = float(m[k, j] - m[j, k])
    else:
        q = [
            float(m[2, 1] - m[1, 2]),
            float(m[0, 2] - m[2, 0]),
            float(m[1, 0] - m[0, 1]),
            float(1 + trace),
        ]
    norm = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return np.array([q[3] / norm, q[0] / norm, q[1] / norm, q[2] / norm])


def _fmt(values: np.ndarray) -> str:
    return " ".join(f"{v:.17g}" for v in np.asarray(values, float).ravel())


#: Capsule radius as a fraction of its segment's length.
CAPSULE_RADIUS = {
    "torso": 0.15,
    "shoulder_girdle": 0.1,
    "upper_arm": 0.08,
    "forearm": 0.08,
    "hand": 0.2,
}
_CAPSULE_RGBA = "0.8 0.7 0.55 1"


def segment_capsules(
    geometry: ChainGeometry,
    segment_inertials: Sequence[tuple[int, float, np.ndarray, np.ndarray]],
) -> dict[int, list[str]]:
    """Visual capsules per segment: DH body index -> ``<geom>`` lines in that body's frame.

    One capsule between the joint centres of each segment, at ``q = 0`` (base frame) moved into
    the body that carries the segment's mass (``segment_inertials``: torso, upper arm,
    forearm, hand): torso (lumbar base to the torso top above it at shoulder height, length D1),
    shoulder girdle (torso top to shoulder, A1), upper arm (shoulder to elbow, D2), forearm
    (elbow to wrist, D3), hand (wrist to palm centre, D4). Radius: :data:`CAPSULE_RADIUS` times
    the length. ``contype = conaffinity = 0``: seen in the viewer, never in contact; the bodies'
    explicit inertials keep the masses (the geoms add none).
    """
    frames = geometry.neutral_frames
    marks = _neutral_landmarks(geometry)
    torso, upper_arm, forearm, hand = (body for body, *_ in segment_inertials)
    top = np.array([0.0, marks["shoulder"][1], 0.0])
    specs = (
        ("torso", torso, np.zeros(3), top),
        ("shoulder_girdle", torso, top, marks["shoulder"]),
        ("upper_arm", upper_arm, marks["shoulder"], marks["elbow"]),
        ("forearm", forearm, marks["elbow"], marks["wrist"]),
        ("hand", hand, marks["wrist"], marks["hand"]),
    )
    out: dict[int, list[str]] = {}
    for segment, body, start, end in specs:
        rot, origin = frames[body, :3, :3], frames[body, :3, 3]
        ends = np.concatenate([rot.T @ (start - origin), rot.T @ (end - origin)])
        radius = CAPSULE_RADIUS[segment] * float(np.linalg.norm(end - start))
        out.setdefault(body, []).append(
            f'<geom name="{segment}" type="capsule" fromto="{_fmt(ends)}" size="{radius:.17g}" '
            f'rgba="{_CAPSULE_RGBA}" contype="0" conaffinity="0"/>'
        )
    return out


def viewer_cameras(geometry: ChainGeometry) -> list[str]:
    """Fixed cameras with the base frame's y up (MuJoCo's free camera keeps z up, which shows
    the person lying on their side): ``front`` faces the person (their right on the viewer's
    left), ``side`` looks from their right; in ``python -m mujoco.viewer`` cycle to them with
    ``]``."""
    marks = _neutral_landmarks(geometry)
    reach = float(sum(np.linalg.norm(marks[b] - marks[a]) for a, b in _ARM))
    height = float(marks["shoulder"][1])
    lateral = float(marks["shoulder"][2])
    far = 1.3 * (height + reach)  # fits the reach in the default 45 deg field of view
    centre = np.array([0.0, 0.6 * height, lateral])
    front, side = centre + np.array([far, 0.0, 0.0]), centre + np.array([0.2 * far, 0.0, far])
    return [
        f'<camera name="front" pos="{_fmt(front)}" xyaxes="0 0 -1 0 1 0"/>',
        f'<camera name="side" pos="{_fmt(side)}" xyaxes="1 0 0 0 1 0"/>',
    ]


_ARM = (("shoulder", "elbow"), ("elbow", "wrist"), ("wrist", "hand"))


def _neutral_landmarks(geometry: ChainGeometry) -> dict[str, np.ndarray]:
    """Joint centres and the palm centre at ``q = 0`` in the base frame [m]."""
    frames = geometry.neutral_frames
    marks = {name: frames[k, :3, 3].copy() for name, k in LANDMARK_FRAME.items()}
    marks["hand"] = (frames[10] @ geometry.transform_10_to_hand)[:3, 3]
    return marks


def build_mjcf(
    geometry: ChainGeometry,
    ranges: JointRanges,
    segment_inertials: Sequence[tuple[int, float, np.ndarray, np.ndarray]],
    name: str = "rhubm",
    payload_mass: float = 0.0,
) -> str:
    """MJCF of the chain: body i = DH frame i at q = 0, hinge i about its local +-z axis, with
    the visual capsules of :func:`segment_capsules` and the cameras of :func:`viewer_cameras`.

    ``segment_inertials``: (DH body, mass, COM, diag inertia) per segment
    (:func:`rhubm_qp.body.inertials.segment_inertials`).
    """
    inertials = {body: (m, com, inertia) for body, m, com, inertia in segment_inertials}
    capsules = segment_capsules(geometry, segment_inertials)
    lines = [
        f'<mujoco model="{name}">',
        '  <compiler angle="radian" autolimits="true"/>',
        '  <option gravity="0 -9.81 0" timestep="0.002"/>',
        "  <worldbody>",
        *[f"    {camera}" for camera in viewer_cameras(geometry)],
    ]
    base_rot = geometry.transform_base_to_dh0[:3, :3]
    indent = "    "
    lines.append(f'{indent}<body name="dh0" pos="0 0 0" quat="{_fmt(_quat(base_rot))}">')
    depth = 1
    for i in range(NUM_JOINTS):
        alpha, a, d, offset = geometry.alpha[i], geometry.a[i], geometry.d[i], geometry.offset[i]
        ca, sa = np.cos(alpha), np.sin(alpha)
        rot_x = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
        co, so = np.cos(offset), np.sin(offset)
        rot_z = np.array([[co, -so, 0], [so, co, 0], [0, 0, 1]])
        pos = np.array([a, 0.0, 0.0]) + rot_x @ np.array([0.0, 0.0, d])
        quat = _quat(rot_x @ rot_z)
        pad = indent * (depth + 1)
        joint = JOINT_NAMES[i]
        lines.append(f'{pad}<body name="{joint}_link" pos="{_fmt(pos)}" quat="{_fmt(quat)}">')
        lo, hi = ranges.lower[i], ranges.upper[i]
        lines.append(
            f'{pad}  <joint name="{joint}" type="hinge" axis="0 0 {geometry.sign[i]:g}" '
            f'range="{lo:.17g} {hi:.17g}" limited="true"/>'
        )
        body = i + 1
        if body in inertials:
            mass, com, inertia = inertials[body]
            lines.append(
                f'{pad}  <inertial pos="{_fmt(com)}" mass="{mass:.17g}" '
                f'diaginertia="{_fmt(inertia)}"/>'
            )
        else:  # massless intermediate body of a multi-axis joint
            lines.append(
                f'{pad}  <inertial pos="0 0 0" mass="1e-9" diaginertia="1e-12 1e-12 1e-12"/>'
            )
        lines += [f"{pad}  {geom}" for geom in capsules.get(body, [])]
        if body == NUM_JOINTS:
            hand = geometry.transform_10_to_hand
            lines.append(
                f'{pad}  <site name="hand" pos="{_fmt(hand[:3, 3])}" '
                f'quat="{_fmt(_quat(hand[:3, :3]))}" size="0.01"/>'
            )
            if payload_mass > 0.0:
                lines.append(
                    f'{pad}  <body name="payload" pos="{_fmt(hand[:3, 3])}">'
                    f'<inertial pos="0 0 0" mass="{payload_mass:.17g}" '
                    'diaginertia="1e-9 1e-9 1e-9"/></body>'
                )
        depth += 1
    for level in range(depth, 0, -1):
        lines.append(indent * level + "</body>")
    lines += ["  </worldbody>", "</mujoco>"]
    return "\n".join(lines) + "\n"
