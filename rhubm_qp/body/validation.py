"""Input validation at the package's boundaries, in one module.

Postures (:func:`as_configuration`), positive and non-negative numbers (the one rule every
factor, gain and damping of the step methods obeys, :func:`nonnegative` / :func:`positive`,
shared by a closed-form method and its QP twin), hand poses (:func:`check_hand_poses`), vectors
and joint weights. Each check raises the caller's project exception with a message naming the
field and saying what was expected and what came.
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.joints import NUM_JOINTS
from rhubm_qp.exceptions import InvalidConfigurationError, MethodError, RhubmError, TrackingError

__all__ = [
    "MAX_RADIANS",
    "MAX_TOL_DEG",
    "MAX_TOL_MM",
    "NUM_JOINTS",
    "ORTHONORMAL_TOL",
    "as_configuration",
    "as_vector",
    "check_can_create",
    "check_degrees_free",
    "check_hand_poses",
    "check_scheduler_address",
    "check_tolerances",
    "damping_option",
    "joint_weights",
    "nonnegative",
    "positive",
    "positive_finite",
]


def positive_finite(value: Any, field: str, error: type[Exception]) -> float:
    """Return ``value`` as a float, raising ``error(field, ...)`` unless finite and > 0."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise error(field, f"expected a number, got {value!r}") from None
    if not math.isfinite(number):
        raise error(field, f"expected a finite number, got {number!r}")
    if number <= 0.0:
        raise error(field, f"expected a positive value, got {number!r}")
    return number


#: The largest |angle| [rad] an entry point takes as radians. A value beyond it (two full turns)
#: is no joint angle in radians; it can only be degrees. One rule for postures, Rajagopal
#: coordinates and joint limits. (Degrees below it, such as a 10 deg elbow, cannot be told from
#: radians by value: they are caught by the unit checks of the readers,
#: :mod:`rhubm_qp.datasets.io.mot`.)
MAX_RADIANS = 4.0 * math.pi


def check_degrees_free(values: Any, name: str, error: Callable[[str], Exception]) -> None:
    """Raise ``error(message)`` when finite ``values`` [rad] exceed :data:`MAX_RADIANS`.

    The message names the field, the largest value and says they look like degrees.
    """
    arr = np.asarray(values, dtype=float)
    finite = np.abs(arr[np.isfinite(arr)])
    if finite.size and float(finite.max()) > MAX_RADIANS:
        raise error(
            f"{name}: |angle| up to {float(finite.max()):.1f} rad; angles are radians, "
            f"these look like degrees (at most {MAX_RADIANS:.2f} rad = 4 pi is taken as "
            "radians; use numpy.deg2rad)"
        )


def as_configuration(q: Any, name: str = "q") -> tuple[NDArray[np.float64], bool]:
    """Validate a joint configuration.

    Args:
        q: Joint angles [rad], shape (10,) or (N, 10).
        name: Name used in error messages.

    Returns:
        The configuration as a float array of shape (N, 10) and whether the input was a single
        configuration (shape (10,)).

    Raises:
        InvalidConfigurationError: Wrong shape, non-finite values, or values so large they
            can only be degrees (|q| > 4 pi).
    """
    try:
        arr = np.asarray(q, dtype=float)
    except (TypeError, ValueError):
        raise InvalidConfigurationError(
            f"{name}: expected numbers, got {type(q).__name__}"
        ) from None
    single = arr.ndim == 1
    if single:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != NUM_JOINTS:
        raise InvalidConfigurationError(
            f"{name}: expected shape (10,) or (N, 10), got {np.shape(q)}"
        )
    if not np.all(np.isfinite(arr)):
        bad = np.unique(np.nonzero(~np.isfinite(arr))[0])
        raise InvalidConfigurationError(
            f"{name}: non-finite joint angles in {bad.size} configuration(s), first at index "
            f"{int(bad[0])}"
        )
    check_degrees_free(arr, name, InvalidConfigurationError)
    return arr, single


# ------------------------------------------------------------------ numbers (options, gains)
def nonnegative(value: Any, name: str, error: Callable[[str], Exception] | None = None) -> float:
    """``value`` as a float, or ``error(message)`` unless finite and >= 0.

    The one rule of every factor, gain, weight and damping of the step methods (``A``, ``B``,
    ``k``, ``damping``, ``joint_limit_potential``): a closed-form method and its QP twin call
    it with the same name. ``error`` defaults to a :class:`~rhubm_qp.exceptions.MethodError`
    naming the option.
    """
    return _number(value, name, error, strict=False)


def positive(value: Any, name: str, error: Callable[[str], Exception] | None = None) -> float:
    """``value`` as a float, or ``error(message)`` unless finite and > 0 (``dt``,
    ``soft_hand_weight``, ``max_joint_velocity``, tolerances)."""
    return _number(value, name, error, strict=True)


def _number(value: Any, name: str, error: Callable[[str], Exception] | None, strict: bool) -> float:
    expected = "a finite number > 0" if strict else "a finite number >= 0"
    try:
        ok = not isinstance(value, bool | str)
        number = float(value) if ok else math.nan
    except (TypeError, ValueError):
        number, ok = math.nan, False
    if ok and math.isfinite(number) and (number > 0.0 if strict else number >= 0.0):
        return number
    message = f"{name}: expected {expected}, got {value!r}"
    if error is None:
        raise MethodError(message, option=name, expected=expected)
    raise error(message)


def damping_option(value: Any, name: str = "damping") -> Any:
    """A closed-form damping (``DampingSpec``): None (exact), a Damping object, or a constant
    factor lambda checked by :func:`nonnegative` (the rule of the QP twin's ``damping``)."""
    if value is None or hasattr(value, "lambda_squared"):
        return value
    return nonnegative(value, name)


# ------------------------------------------------------------------------- hand poses
#: Tolerance on |R^T R - I| and on the bottom row of the hand poses.
ORTHONORMAL_TOL = 1e-6


def check_hand_poses(hand: Any) -> NDArray[np.float64]:
    """Hand poses (N, 4, 4) as floats, checked to be finite rigid transforms.

    Raises:
        TrackingError: Wrong shape, non-finite values (naming the first frame) or a pose that
            is not a rigid transform (naming it).
    """
    try:
        arr = np.asarray(hand, dtype=float)
    except (TypeError, ValueError):
        raise TrackingError(f"hand: expected numbers, got {type(hand).__name__}") from None
    if arr.ndim != 3 or arr.shape[1:] != (4, 4) or arr.shape[0] < 1:
        raise TrackingError(f"hand: expected poses of shape (N, 4, 4), N >= 1; got {arr.shape}")
    finite = np.all(np.isfinite(arr), axis=(1, 2))
    if not np.all(finite):
        bad = np.nonzero(~finite)[0]
        raise TrackingError(
            f"hand: non-finite values in {bad.size} pose(s), first at frame {int(bad[0])}"
        )
    rot = arr[:, :3, :3]
    gram = np.swapaxes(rot, 1, 2) @ rot - np.eye(3)
    deviation = np.max(np.abs(gram), axis=(1, 2))
    bottom = np.max(np.abs(arr[:, 3] - np.array([0.0, 0.0, 0.0, 1.0])), axis=1)
    det = np.linalg.det(rot)
    bad = np.nonzero((deviation > ORTHONORMAL_TOL) | (bottom > ORTHONORMAL_TOL) | (det <= 0))[0]
    if bad.size:
        k = int(bad[0])
        raise TrackingError(
            f"hand: pose {k} is not a rigid transform (|R^T R - I| = {deviation[k]:.2e}, "
            f"det R = {det[k]:.4f}, bottom row {arr[k, 3].tolist()}; expected an orthonormal "
            f"rotation with det +1 and bottom row [0, 0, 0, 1]); {bad.size} bad pose(s)"
        )
    return arr


# ----------------------------------------------------------------------------- vectors
def as_vector(value: Any, size: int, name: str, error: Callable[[str], Exception]) -> Any:
    """``value`` broadcast to a finite float vector (size,), or ``error(message)``."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise error(f"{name}: expected numbers, got {type(value).__name__}") from None
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    if arr.shape != (size,) or not np.all(np.isfinite(arr)):
        raise error(f"{name}: expected a finite number or ({size},) array, got {np.shape(value)}")
    return arr


def joint_weights(value: Any, name: str, error: Callable[[str], Exception]) -> Any:
    """Joint weights (10,) > 0 as floats (``inf`` allowed: it freezes a joint), or ``error``."""
    try:
        weights = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise error(f"{name}: expected {NUM_JOINTS} numbers, got {type(value).__name__}") from None
    if weights.shape != (NUM_JOINTS,) or np.any(np.isnan(weights)) or np.any(weights <= 0.0):
        raise error(
            f"{name}: expected {NUM_JOINTS} values > 0 (inf freezes a joint), got "
            f"{np.array2string(weights)}"
        )
    return weights


# --------------------------------------------------------------------- tracking tolerances
#: Largest position tolerance [mm]: beyond 50 mm (a third of a hand length) "converged" says
#: nothing about tracking a hand.
MAX_TOL_MM = 50.0
#: Largest orientation tolerance [deg].
MAX_TOL_DEG = 45.0


def check_tolerances(tol_mm: Any, tol_deg: Any, error: Callable[[str], Exception]) -> None:
    """``error(message)`` unless ``0 < tol_mm <= MAX_TOL_MM`` [mm] and
    ``0 < tol_deg <= MAX_TOL_DEG`` [deg] (the one rule of ``track``, ``evaluate`` and the CLI)."""
    for name, value, bound, unit in (
        ("tol_mm", tol_mm, MAX_TOL_MM, "mm"),
        ("tol_deg", tol_deg, MAX_TOL_DEG, "deg"),
    ):
        number = positive(value, name, error)
        if number > bound:
            raise error(
                f"{name}: expected a tolerance in (0, {bound:g}] {unit}, got {number:g}; a "
                f"tolerance above {bound:g} {unit} accepts any pose as tracked"
            )


# ---------------------------------------------------------------------- dask schedulers
_ADDRESS_SCHEMES = ("tcp", "tls", "inproc", "ucx", "ws", "wss")


def check_scheduler_address(address: Any, error: Callable[[str], Exception]) -> None:
    """``error(message)`` unless ``address`` is a dask scheduler address (``host:port`` or
    ``scheme://host:port`` with a known scheme and a port 1-65535), checked without connecting.
    A ``distributed.Client`` object is accepted as it is."""
    if not isinstance(address, str):
        if type(address).__name__ == "Client":
            return
        raise error(f"scheduler: expected an address 'host:port', got {type(address).__name__}")
    text = address.strip()
    scheme, sep, rest = text.partition("://")
    if not sep:
        scheme, rest = "tcp", text
    if scheme == "inproc":
        return
    host, colon, port = rest.rpartition(":")
    if (
        scheme not in _ADDRESS_SCHEMES
        or not colon
        or not host
        or not port.isdigit()
        or not 0 < int(port) < 65536
    ):
        raise error(
            f"scheduler: {address!r} is not a dask scheduler address; expected host:port or "
            f"scheme://host:port (scheme one of {', '.join(_ADDRESS_SCHEMES)}), e.g. "
            "tcp://127.0.0.1:8786"
        )


def _nearest_existing(path: Path) -> Path:
    for parent in (path, *path.parents):
        if parent.exists():
            return parent
    return Path(".")  # pragma: no cover - the root exists


def check_can_create(path: str | Path, what: str = "--out") -> None:
    """Check, leaving nothing behind, that ``path`` (a file or folder, existing or not) can be
    created: its nearest existing parent is a folder this process can write in.

    Raises:
        RhubmError: Naming ``what``, the path and the reason.
    """
    path = Path(path)
    parent = _nearest_existing(path.absolute().parent)
    problem = None if parent.is_dir() else "not a folder"
    if problem is None:
        try:  # the only sure test (permissions, read-only or special file systems): a
            # nameless file made and gone at once; nothing is left in the folder
            with tempfile.TemporaryFile(dir=parent):
                pass
        except OSError as exc:
            problem = exc.strerror or str(exc)
    if problem is not None:
        raise RhubmError(f"{what} {path}: cannot write there ({parent}: {problem})")
