"""The hand path a prediction starts from: the ``HAND`` CSV of ``rhubm-qp predict``.

**Format.** A comma-separated file with a header line and one row per frame::

    time,x,y,z[,qw,qx,qy,qz]

``time`` in seconds (finite, strictly increasing), ``x, y, z`` the palm centre in metres in the
model's **base frame** (x forward, y up, z to the person's right, origin at the lumbar base:
the frame of :meth:`rhubm_qp.UpperBodyModel.hand_pose`), and optionally the hand frame's
orientation as a unit quaternion, scalar first, rotating hand-frame vectors into the base frame.
The hand frame (:mod:`rhubm_qp.body.model`): at the anatomical posture (``q = 0``: arm hanging, palm
forward) it is the base frame, so ``x_hand`` points out of the palm, ``y_hand`` from the palm
centre toward the wrist (proximal) and ``z_hand`` to the thumb side (for a right hand, to the
right). Lines starting with ``#`` and blank lines are skipped. Without the quaternion columns
the prediction is position-only (:mod:`rhubm_qp.prediction.run`).

**A left hand** is given in the same base frame (so usually at negative z) and its frame is the
mirror image of a right hand's: ``M R M`` with ``M = diag(1, 1, -1)`` for a right-hand rotation
``R`` (at ``q = 0`` also the identity, ``z_hand`` then pointing to the left, the thumb side).
:meth:`HandPath.mirrored` turns it into the right-arm model's input, as the data sets mirror a
left arm (:mod:`rhubm_qp.datasets.ue_adl.participant`: the lab's x = 0 plane, which is the
base frame's z = 0 plane).

**Checks** (every fault is a :class:`~rhubm_qp.exceptions.DataFormatError` naming the file and
line): the header; a number in every cell; finite values; strictly increasing times (a
duplicate or a step back names both lines); a quaternion whose norm is within
:data:`QUATERNION_TOLERANCE` of 1 is normalised, one further off is refused; coordinates beyond
:data:`MAX_COORDINATE_M` from the lumbar base are refused as probably millimetres
(:class:`~rhubm_qp.exceptions.UnitError`).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.exceptions import DataFormatError, UnitError

Array = NDArray[np.float64]

POSITION_COLUMNS = ("time", "x", "y", "z")
QUATERNION_COLUMNS = ("qw", "qx", "qy", "qz")
#: Largest distance [m] of the palm centre from the lumbar base: no person reaches 3 m, so a
#: larger coordinate is millimetres (or another unit) and is refused.
MAX_COORDINATE_M = 3.0
#: A quaternion with ``| |q| - 1 |`` within this is normalised; further off it is refused.
QUATERNION_TOLERANCE = 0.01
#: The mirror of the base frame through its z = 0 plane (the person's sagittal plane).
MIRROR = np.diag([1.0, 1.0, -1.0])


def quaternion_to_matrix(quat: Array) -> Array:
    """Rotation matrices (N, 3, 3) of unit quaternions (N, 4), scalar first."""
    w, x, y, z = (quat[:, k] for k in range(4))
    out = np.empty((quat.shape[0], 3, 3))
    out[:, 0, 0] = 1 - 2 * (y * y + z * z)
    out[:, 0, 1] = 2 * (x * y - w * z)
    out[:, 0, 2] = 2 * (x * z + w * y)
    out[:, 1, 0] = 2 * (x * y + w * z)
    out[:, 1, 1] = 1 - 2 * (x * x + z * z)
    out[:, 1, 2] = 2 * (y * z - w * x)
    out[:, 2, 0] = 2 * (x * z - w * y)
    out[:, 2, 1] = 2 * (y * z + w * x)
    out[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return out


def matrix_to_quaternion(rot: Array) -> Array:
    """Unit quaternions (N, 4), scalar first and ``qw >= 0``, of rotation matrices (N, 3, 3)."""
    from scipy.spatial.transform import Rotation

    xyzw = Rotation.from_matrix(np.asarray(rot, float)).as_quat()
    quat = np.concatenate([xyzw[:, 3:], xyzw[:, :3]], axis=1)
    quat[quat[:, 0] < 0] *= -1.0
    return quat


@dataclass(frozen=True, eq=False)
class HandPath:
    """A hand path: times, palm-centre positions and, optionally, hand-frame rotations.

    Attributes:
        time: (N,) [s], strictly increasing.
        position: (N, 3) palm centre [m], base frame.
        rotation: (N, 3, 3) hand frame in the base frame, or None (position-only).
        source: Where it came from (a file name), for messages.
        lines: (N,) the file line of each frame (0 when not from a file).
    """

    time: Array
    position: Array
    rotation: Array | None = None
    source: str = ""
    lines: NDArray[np.int64] | None = None

    @property
    def n_frames(self) -> int:
        return int(self.time.shape[0])

    @property
    def position_only(self) -> bool:
        """True when the path gives no orientation."""
        return self.rotation is None

    def poses(self, rotation: Array | None = None) -> Array:
        """(N, 4, 4) transforms; ``rotation`` (N, 3, 3) replaces a missing (or the) rotation."""
        rot = self.rotation if rotation is None else rotation
        if rot is None:
            raise DataFormatError(self.source or "hand", "no orientation: a position-only path")
        out = np.zeros((self.n_frames, 4, 4))
        out[:, :3, :3] = rot
        out[:, :3, 3] = self.position
        out[:, 3, 3] = 1.0
        return out

    def mirrored(self) -> HandPath:
        """The path mirrored through the base frame's z = 0 plane (a left hand as a right one,
        module docstring); mirroring twice gives the path back."""
        rot = None if self.rotation is None else MIRROR @ self.rotation @ MIRROR
        return HandPath(self.time, self.position @ MIRROR, rot, self.source, self.lines)

    def quaternions(self) -> Array | None:
        """(N, 4) scalar-first unit quaternions of :attr:`rotation`, or None."""
        return None if self.rotation is None else matrix_to_quaternion(self.rotation)


def hand_path(
    time: Any,
    position: Any,
    quaternion: Any = None,
    *,
    rotation: Any = None,
    source: str = "hand",
    lines: Any = None,
) -> HandPath:
    """A checked :class:`HandPath` from arrays (module docstring: every check of the CSV).

    Args:
        time: (N,) [s].
        position: (N, 3) [m], base frame.
        quaternion: (N, 4) scalar first, or None.
        rotation: (N, 3, 3) instead of ``quaternion`` (checked orthonormal, det +1).
        source: Named in messages.
        lines: (N,) file line per frame (messages name lines instead of frames).

    Raises:
        DataFormatError: A shape, a non-finite value, times not increasing, a quaternion far
            from unit norm. UnitError: a coordinate beyond :data:`MAX_COORDINATE_M`.
    """
    t = np.asarray(time, dtype=float).reshape(-1)
    p = np.asarray(position, dtype=float)
    n = t.shape[0]
    where = np.arange(1, n + 1) if lines is None else np.asarray(lines, dtype=np.int64)

    def at(k: int) -> str:
        return f"line {int(where[k])}" if lines is not None else f"frame {k}"

    if n < 1:
        raise DataFormatError(source, "no hand frames (expected at least one row)")
    if p.shape != (n, 3):
        raise DataFormatError(source, f"positions: expected ({n}, 3), got {p.shape}")
    for name, values in (("time", t[:, None]), ("x/y/z", p)):
        bad = ~np.all(np.isfinite(values), axis=1)
        if bad.any():
            raise DataFormatError(source, f"{name}: non-finite value at {at(int(np.argmax(bad)))}")
    if n > 1:
        step = np.diff(t)
        if np.any(step <= 0):
            k = int(np.argmax(step <= 0))
            raise DataFormatError(
                source,
                f"time must increase strictly: {at(k + 1)} has t = {float(t[k + 1])!r} s after "
                f"t = {float(t[k])!r} s at {at(k)}",
            )
    far = np.max(np.abs(p), axis=1)
    if np.any(far > MAX_COORDINATE_M):
        k = int(np.argmax(far > MAX_COORDINATE_M))
        raise UnitError(
            source,
            f"a coordinate of {far[k]:g} at {at(k)} is beyond {MAX_COORDINATE_M:g} m from the "
            "lumbar base: the positions are probably millimetres; give them in metres",
        )
    rot = None
    if quaternion is not None and rotation is not None:
        raise DataFormatError(source, "give quaternion or rotation, not both")
    if quaternion is not None:
        quat = np.asarray(quaternion, dtype=float)
        if quat.shape != (n, 4):
            raise DataFormatError(source, f"quaternions: expected ({n}, 4), got {quat.shape}")
        bad = ~np.all(np.isfinite(quat), axis=1)
        if bad.any():
            raise DataFormatError(
                source, f"qw/qx/qy/qz: non-finite value at {at(int(np.argmax(bad)))}"
            )
        norm = np.linalg.norm(quat, axis=1)
        off = np.abs(norm - 1.0) > QUATERNION_TOLERANCE
        if off.any():
            k = int(np.argmax(off))
            raise DataFormatError(
                source,
                f"the quaternion at {at(k)} has norm {norm[k]:.4g}, not 1 (within "
                f"{QUATERNION_TOLERANCE:g}): expected a unit quaternion qw,qx,qy,qz",
            )
        rot = quaternion_to_matrix(quat / norm[:, None])
    elif rotation is not None:
        rot = np.asarray(rotation, dtype=float)
        if rot.shape != (n, 3, 3) or not np.all(np.isfinite(rot)):
            raise DataFormatError(source, f"rotations: expected finite ({n}, 3, 3)")
        gram = np.abs(np.swapaxes(rot, 1, 2) @ rot - np.eye(3)).max(axis=(1, 2))
        bad = (gram > 1e-6) | (np.linalg.det(rot) <= 0)
        if bad.any():
            raise DataFormatError(
                source, f"the rotation at {at(int(np.argmax(bad)))} is not a rotation matrix"
            )
    return HandPath(t, p, rot, source, None if lines is None else where)


def read_hand_csv(path: str | Path) -> HandPath:
    """Read a ``HAND`` CSV (module docstring).

    Raises:
        DataFormatError: The file cannot be read, a wrong header, a cell that is no number, a
            row of the wrong length, and every check of :func:`hand_path` (naming the line).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise DataFormatError(path, f"cannot be read ({exc})") from None
    rows: list[tuple[int, list[str]]] = []
    for number, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        rows.append((number, next(csv.reader([stripped]))))
    if not rows:
        raise DataFormatError(path, "empty: expected the header time,x,y,z[,qw,qx,qy,qz]")
    header_line, header = rows[0]
    names = [h.strip().lower() for h in header]
    full = [*POSITION_COLUMNS, *QUATERNION_COLUMNS]
    if names not in (list(POSITION_COLUMNS), full):
        raise DataFormatError(
            path,
            f"header {','.join(header)!r}: expected 'time,x,y,z' or 'time,x,y,z,qw,qx,qy,qz' "
            "(seconds, metres, a scalar-first unit quaternion)",
            line=header_line,
        )
    width = len(names)
    values = np.empty((len(rows) - 1, width))
    lines = np.empty(len(rows) - 1, dtype=np.int64)
    for k, (number, cells) in enumerate(rows[1:]):
        if len(cells) != width:
            raise DataFormatError(
                path, f"{len(cells)} values, expected {width} ({','.join(names)})", line=number
            )
        for j, cell in enumerate(cells):
            try:
                values[k, j] = float(cell)
            except ValueError:
                raise DataFormatError(
                    path, f"{names[j]}: {cell.strip()!r} is not a number", line=number
                ) from None
        lines[k] = number
    return hand_path(
        values[:, 0],
        values[:, 1:4],
        values[:, 4:8] if width == 8 else None,
        source=str(path),
        lines=lines,
    )


def write_hand_csv(path: str | Path, hand: HandPath) -> None:
    """Write a :class:`HandPath` as a ``HAND`` CSV (every digit kept: ``repr`` of floats)."""
    quat = hand.quaternions()
    header = list(POSITION_COLUMNS) + ([] if quat is None else list(QUATERNION_COLUMNS))
    lines = [",".join(header)]
    for k in range(hand.n_frames):
        cells = [hand.time[k], *hand.position[k]] + ([] if quat is None else list(quat[k]))
        lines.append(",".join(repr(float(c)) for c in cells))
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")


def poses_to_path(time: Any, poses: Any, *, position_only: bool = False) -> HandPath:
    """A :class:`HandPath` from (N, 4, 4) poses (e.g. a measured trial's ``trial.hand``)."""
    h = np.asarray(poses, dtype=float)
    return hand_path(time, h[:, :3, 3], rotation=None if position_only else h[:, :3, :3])


def angle_between(a: Array, b: Array) -> Array:
    """Angles [rad] (N,) between rotations (N, 3, 3)."""
    rel = np.swapaxes(a, 1, 2) @ b
    cos = (np.trace(rel, axis1=1, axis2=2) - 1.0) / 2.0
    return np.arccos(np.clip(cos, -1.0, 1.0))


__all__ = [
    "MAX_COORDINATE_M",
    "MIRROR",
    "QUATERNION_TOLERANCE",
    "HandPath",
    "angle_between",
    "hand_path",
    "matrix_to_quaternion",
    "poses_to_path",
    "quaternion_to_matrix",
    "read_hand_csv",
    "write_hand_csv",
]
