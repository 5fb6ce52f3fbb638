"""Normalisation of criterion series and of phases to 0..100 % (chapter 5, steps 2-3).

Step 2 scales each criterion per trial to 0..1 (:func:`normalise_minmax`); step 3 splits the
trial at its phase boundaries (:func:`phase_edges`) and resamples each phase to ``n_points``
(:func:`time_normalise`, :func:`phase_curves`). The module docstring of
:mod:`rhubm_qp.evaluate.analysis.phase_dominance` states the conventions.
"""

from __future__ import annotations

import itertools
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.criteria import CRITERIA
from rhubm_qp.exceptions import ScheduleError

Array = NDArray[np.float64]
Normalisation = Literal["trial", "none"]
Orientation = Literal["value", "goal"]

#: Points per time-normalised phase (0, 1, ..., 100 % of the phase).
N_POINTS = 101


def normalise_minmax(values: Any) -> Array:
    """``(f - min f) / (max f - min f)`` of a series (N,); a constant series gives zeros."""
    f = np.asarray(values, dtype=float)
    low, span = float(np.min(f)), float(np.ptp(f))
    return (f - low) / span if span > 0.0 else np.zeros_like(f)


def time_normalise(
    values: Any, n_points: int = N_POINTS, start: float = 0.0, end: float | None = None
) -> Array:
    """Resample samples ``values`` (N,) at ``n_points`` equally spaced times from ``start`` to
    ``end`` [frames, default the last sample] by linear interpolation, (n_points,)."""
    f = np.asarray(values, dtype=float)
    stop = f.size - 1.0 if end is None else float(end)
    return np.interp(np.linspace(float(start), stop, int(n_points)), np.arange(f.size), f)


def prepare_series(
    name: str, f: Array, normalisation: Normalisation, orientation: Orientation
) -> Array:
    """Step 2 of :mod:`~rhubm_qp.evaluate.analysis.phase_dominance`: normalised (oriented)
    values."""
    out = normalise_minmax(f) if normalisation == "trial" else f
    minimised = name.upper() in CRITERIA and not CRITERIA[name.upper()].maximize
    return 1.0 - out if orientation == "goal" and minimised else out


def phase_edges(phases: Any, n: int, i: int, n_trials: int) -> tuple[Array, tuple[str, ...] | None]:
    """Boundary frames (P + 1,) [frames, floats] of trial ``i`` (N = ``n`` frames)."""
    if n < 2:
        raise ScheduleError(f"trial {i}: {n} frame(s); a phase needs at least 2")
    if hasattr(phases, "phase_at"):  # a rhubm_qp.ik.phases.Schedule
        bounds = phases.phase_at(n).bounds
        edges = np.array([b[0] for b in bounds] + [n - 1], dtype=float)
        names: tuple[str, ...] | None = tuple(p.name for p in phases.phases)
    else:
        names = None
        try:
            arr = np.asarray(phases, dtype=float)
        except (TypeError, ValueError):
            raise ScheduleError(
                "phases: expected a Schedule, fractions [0, ..., 1] or per-trial frames"
            ) from None
        if arr.ndim == 1:
            if arr.size < 2 or arr[0] != 0.0 or arr[-1] != 1.0:
                raise ScheduleError(f"phases: fractions must run from 0 to 1, got {arr.tolist()}")
            edges = arr * (n - 1)
        elif arr.ndim == 2 and arr.shape[0] == n_trials:
            edges = arr[i]
            if np.any(edges != np.round(edges)) or edges[0] != 0 or edges[-1] != n - 1:
                raise ScheduleError(
                    f"phases: trial {i}: boundary frames must be integers from 0 to {n - 1} "
                    f"(the trial's last frame), got {edges.tolist()}"
                )
        else:
            raise ScheduleError(
                f"phases: expected fractions (P+1,) or one row of frames per trial "
                f"({n_trials}, P+1), got shape {arr.shape}"
            )
    if np.any(np.diff(edges) <= 0.0):
        raise ScheduleError(
            f"phases: trial {i} ({n} frames): boundaries {edges.tolist()} are not strictly "
            "increasing (a phase would be empty)"
        )
    return edges, names


def phase_curves(f: Array, edges: Array, n_points: int) -> Array:
    """Time-normalised phases (P, n_points) of the series ``f``."""
    return np.stack([time_normalise(f, n_points, a, b) for a, b in itertools.pairwise(edges)])


__all__ = [
    "N_POINTS",
    "Normalisation",
    "Orientation",
    "normalise_minmax",
    "phase_curves",
    "phase_edges",
    "prepare_series",
    "time_normalise",
]
