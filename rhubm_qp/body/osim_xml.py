"""OpenSim 4 XML elements (bodies, custom joints, frames, geometry, markers) as text lines.

Used by :mod:`rhubm_qp.body.osim`. Numbers are written with 17 significant digits (exact doubles);
rotations as OpenSim's frame ``orientation``: body-fixed X-Y-Z angles [rad].
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def fmt(values: Sequence[float] | Array | float) -> str:
    return " ".join(f"{float(v):.17g}" for v in np.atleast_1d(np.asarray(values, float)))


def euler_xyz(rot: Array) -> Array:
    """Body-fixed X-Y-Z angles [rad] of ``R = Rx(a) Ry(b) Rz(c)``; at gimbal lock ``c = 0``."""
    b = np.arcsin(np.clip(rot[0, 2], -1.0, 1.0))
    if np.hypot(rot[0, 0], rot[0, 1]) < 1e-12:
        return np.array([np.arctan2(rot[2, 1], rot[1, 1]), b, 0.0])
    return np.array([np.arctan2(-rot[1, 2], rot[2, 2]), b, np.arctan2(-rot[0, 1], rot[0, 0])])


def aligning_y(direction: Array) -> Array:
    """A rotation taking +y onto ``direction`` (OpenSim cylinders lie along their frame's y)."""
    y = direction / np.linalg.norm(direction)
    helper = np.array([1.0, 0.0, 0.0]) if abs(y[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
    x = np.cross(y, helper)
    x /= np.linalg.norm(x)
    return np.column_stack([x, y, np.cross(x, y)])


def complement(axes: Array) -> list[Array]:
    """Unit axes completing ``axes`` (k, 3) to three independent ones (a ``SpatialTransform``
    needs three rotation axes; the extra ones turn by a constant 0)."""
    basis = [a / np.linalg.norm(a) for a in axes]
    for e in np.eye(3):
        if len(basis) == 3:
            break
        v = e - sum((e @ b) * b for b in basis)
        if np.linalg.norm(v) > 1e-6:
            basis.append(v / np.linalg.norm(v))
    return basis[len(axes) :]


def offset_frame(
    name: str, parent: str, translation: Array, rotation: Array, inner: Sequence[str] = ()
) -> list[str]:
    """A ``PhysicalOffsetFrame`` on ``parent`` (a path), with ``inner`` lines inside it."""
    return [
        f'<PhysicalOffsetFrame name="{name}">',
        f"  <socket_parent>{parent}</socket_parent>",
        f"  <translation>{fmt(translation)}</translation>",
        f"  <orientation>{fmt(euler_xyz(rotation))}</orientation>",
        *["  " + line for line in inner],
        "</PhysicalOffsetFrame>",
    ]


def cylinder_frame(name: str, start: Array, end: Array, radius: float, color: str) -> list[str]:
    """A cylinder from ``start`` to ``end`` (owner's coordinates [m]) on its own offset frame."""
    length = float(np.linalg.norm(end - start))
    geometry = [
        "<attached_geometry>",
        f'  <Cylinder name="{name}_geometry">',
        "    <socket_frame>..</socket_frame>",
        f"    <Appearance><color>{color}</color></Appearance>",
        f"    <radius>{radius:.17g}</radius>",
        f"    <half_height>{length / 2.0:.17g}</half_height>",
        "  </Cylinder>",
        "</attached_geometry>",
    ]
    return offset_frame(name, "..", (start + end) / 2.0, aligning_y(end - start), geometry)


def brick_frame(
    name: str, translation: Array, rotation: Array, half_lengths: Array, color: str
) -> list[str]:
    """An offset frame carrying a box of the given half lengths [m], centred on it."""
    geometry = [
        "<attached_geometry>",
        f'  <Brick name="{name}_geometry">',
        "    <socket_frame>..</socket_frame>",
        f"    <Appearance><color>{color}</color></Appearance>",
        f"    <half_lengths>{fmt(half_lengths)}</half_lengths>",
        "  </Brick>",
        "</attached_geometry>",
    ]
    return offset_frame(name, "..", translation, rotation, geometry)


def body(
    name: str, mass: float, com: Array, inertia: Array, components: Sequence[str]
) -> list[str]:
    """A ``Body``: mass [kg], centre of mass [m] and inertia about it [kg m^2] (3, 3), both in
    the body frame, with ``components`` (frames) inside."""
    six = [inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2]]
    return [
        f'<Body name="{name}">',
        f"  <mass>{mass:.17g}</mass>",
        f"  <mass_center>{fmt(com)}</mass_center>",
        f"  <inertia>{fmt(six)}</inertia>",
        "  <components>",
        *["    " + line for line in components],
        "  </components>",
        "</Body>",
    ]


def coordinate(name: str, lower: float, upper: float, default: float) -> list[str]:
    """An unclamped, unlocked rotational ``Coordinate`` [rad]."""
    return [
        f'<Coordinate name="{name}">',
        f"  <default_value>{default:.17g}</default_value>",
        f"  <range>{fmt([lower, upper])}</range>",
        "  <clamped>false</clamped>",
        "  <locked>false</locked>",
        "</Coordinate>",
    ]


def _transform_axis(name: str, axis: Array, coordinate_name: str | None) -> list[str]:
    function = (
        '<LinearFunction name="function"><coefficients>1 0</coefficients></LinearFunction>'
        if coordinate_name
        else '<Constant name="function"><value>0</value></Constant>'
    )
    return [
        f'<TransformAxis name="{name}">',
        f"  <coordinates>{coordinate_name or ''}</coordinates>",
        f"  <axis>{fmt(axis)}</axis>",
        f"  {function}",
        "</TransformAxis>",
    ]


def custom_joint(
    name: str,
    parent: str,
    child: str,
    translation: Array,
    axes: Array,
    coordinates: Sequence[list[str]],
    names: Sequence[str],
) -> list[str]:
    """A ``CustomJoint`` from body ``parent`` (or ``ground``) to ``child``: the child's origin
    at ``translation`` [m] in the parent frame, the frames aligned, rotations about ``axes``
    (k, 3; parent coordinates) by the coordinates ``names`` in order (body-fixed), no
    translation."""
    parent_path = "/ground" if parent == "ground" else f"/bodyset/{parent}"
    lines = [
        f'<CustomJoint name="{name}">',
        f"  <socket_parent_frame>{parent}_offset</socket_parent_frame>",
        f"  <socket_child_frame>{child}_offset</socket_child_frame>",
        "  <coordinates>",
        *["    " + line for c in coordinates for line in c],
        "  </coordinates>",
        "  <frames>",
    ]
    for frame in (
        offset_frame(f"{parent}_offset", parent_path, translation, np.eye(3)),
        offset_frame(f"{child}_offset", f"/bodyset/{child}", np.zeros(3), np.eye(3)),
    ):
        lines += ["    " + line for line in frame]
    lines += ["  </frames>", "  <SpatialTransform>"]
    for k, axis in enumerate([*axes, *complement(np.asarray(axes))]):
        label = names[k] if k < len(names) else None
        lines += ["    " + line for line in _transform_axis(f"rotation{k + 1}", axis, label)]
    for k, axis in enumerate(np.eye(3)):
        lines += ["    " + line for line in _transform_axis(f"translation{k + 1}", axis, None)]
    return [*lines, "  </SpatialTransform>", "</CustomJoint>"]


def marker(name: str, body_name: str, location: Array) -> list[str]:
    return [
        f'<Marker name="{name}">',
        f"  <socket_parent_frame>/bodyset/{body_name}</socket_parent_frame>",
        f"  <location>{fmt(location)}</location>",
        "  <fixed>true</fixed>",
        "</Marker>",
    ]
