"""MJCF generation for :class:`rhubm_qp.model.UpperBodyModel` (``model.mjcf()``), from the
chain's geometry record, its joint ranges and its segment inertials."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from rhubm_qp.joints import JOINT_NAMES, NUM_JOINTS

if TYPE_CHECKING:
    from rhubm_qp.geometry import ChainGeometry
    from rhubm_qp.joint_ranges import JointRanges


def _quat(rot: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix."""
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(rot).as_quat()
    return np.array([w, x, y, z])


def _fmt(values: np.ndarray) -> str:
    return " ".join(f"{v:.17g}" for v in np.asarray(values, float).ravel())


def build_mjcf(
    geometry: ChainGeometry,
    ranges: JointRanges,
    segment_inertials: Sequence[tuple[int, float, np.ndarray, np.ndarray]],
    name: str = "rhubm",
    payload_mass: float = 0.0,
) -> str:
    """MJCF of the chain: body i = DH frame i at q = 0, hinge i about its local +-z axis.

    ``segment_inertials``: (DH body, mass, COM, diag inertia) per segment
    (:func:`rhubm_qp._inertials.segment_inertials`).
    """
    inertials = {body: (m, com, inertia) for body, m, com, inertia in segment_inertials}
    lines = [
        f'<mujoco model="{name}">',
        '  <compiler angle="radian" autolimits="true"/>',
        '  <option gravity="0 -9.81 0" timestep="0.002"/>',
        "  <worldbody>",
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
