"""A hand path through a few waypoints: minimum jerk (``rhubm-qp predict --waypoints``).

Between two consecutive waypoints ``k`` and ``k + 1`` (times ``t_k < t_{k+1}``) the palm centre
follows the minimum-jerk point-to-point profile of Flash and Hogan (1985, J Neurosci 5:1688):

    p(t) = p_k + (p_{k+1} - p_k) s(tau),   s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5,
    tau = (t - t_k) / (t_{k+1} - t_k),

the straight-line path with a bell-shaped speed that minimises the integrated squared jerk for
a hand starting and ending at rest. The hand comes to rest at every waypoint (velocity and
acceleration zero there), as a hand does at a cup or at the mouth. The orientation is
interpolated on SO(3) along the same time scaling: the geodesic (slerp) from ``R_k`` to
``R_{k+1}``, ``R(t) = R_k exp(s(tau) log(R_k^T R_{k+1}))``, so it also starts and ends each
segment at rest; without orientations the path is position-only.

**Sampling.** Each segment gets ``max(1, round((t_{k+1} - t_k) rate))`` equal steps, so every
waypoint is a sample, exactly at its own time (the rate inside a segment is within half a step
of ``rate``); the path passes each waypoint exactly (to rounding), and the prediction is
then asked to reach it within the tracking tolerances (1 mm, 1 deg by default).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.exceptions import DataFormatError
from rhubm_qp.prediction.hand_input import HandPath

Array = NDArray[np.float64]

#: Sample rate of a waypoint path [Hz] unless given.
DEFAULT_RATE_HZ = 100.0
#: Largest sample rate [Hz] (a bound on the frames a short file can ask for).
MAX_RATE_HZ = 2000.0
#: Most frames a waypoint path may have (10 minutes at 100 Hz).
MAX_FRAMES = 60_000


def minimum_jerk(tau: Array) -> Array:
    """Flash and Hogan's normalised position ``s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5``."""
    t = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    return t**3 * (10.0 - 15.0 * t + 6.0 * t * t)


def waypoint_path(
    waypoints: HandPath, rate: float = DEFAULT_RATE_HZ
) -> tuple[HandPath, NDArray[np.int64]]:
    """The minimum-jerk path through ``waypoints`` (module docstring).

    Returns:
        The sampled path and the sample index of each waypoint.

    Raises:
        DataFormatError: Fewer than two waypoints, a bad rate, or too many frames.
    """
    from scipy.spatial.transform import Rotation, Slerp

    if not (isinstance(rate, int | float) and math.isfinite(rate) and 0 < rate <= MAX_RATE_HZ):
        raise DataFormatError(
            waypoints.source, f"--rate: expected a number in (0, {MAX_RATE_HZ:g}] Hz, got {rate!r}"
        )
    n = waypoints.n_frames
    if n < 2:
        raise DataFormatError(
            waypoints.source, f"waypoints: expected at least two rows (a start and a goal), got {n}"
        )
    t = waypoints.time
    steps = np.maximum(1, np.round(np.diff(t) * float(rate)).astype(np.int64))
    total = int(steps.sum()) + 1
    if total > MAX_FRAMES:
        raise DataFormatError(
            waypoints.source,
            f"waypoints from {t[0]:g} to {t[-1]:g} s at {rate:g} Hz give {total} frames; at "
            f"most {MAX_FRAMES} (lower --rate)",
        )
    index = np.concatenate([[0], np.cumsum(steps)])
    time = np.empty(total)
    position = np.empty((total, 3))
    rotation = None if waypoints.rotation is None else np.empty((total, 3, 3))
    for k in range(n - 1):
        m = int(steps[k])
        tau = np.arange(m) / m
        s = minimum_jerk(tau)
        rows = slice(int(index[k]), int(index[k + 1]))
        time[rows] = t[k] + tau * (t[k + 1] - t[k])
        delta = waypoints.position[k + 1] - waypoints.position[k]
        position[rows] = waypoints.position[k] + s[:, None] * delta
        if rotation is not None and waypoints.rotation is not None:
            ends = Rotation.from_matrix(waypoints.rotation[k : k + 2])
            rotation[rows] = Slerp([0.0, 1.0], ends)(s).as_matrix()
    time[-1] = t[-1]
    position[-1] = waypoints.position[-1]
    if rotation is not None and waypoints.rotation is not None:
        rotation[-1] = waypoints.rotation[-1]
        rotation[index] = waypoints.rotation  # the waypoints themselves, exactly
    path = HandPath(time, position, rotation, f"{waypoints.source} (minimum jerk, {rate:g} Hz)")
    return path, index


__all__ = ["DEFAULT_RATE_HZ", "MAX_FRAMES", "MAX_RATE_HZ", "minimum_jerk", "waypoint_path"]
