"""Zero-lag low-pass filtering of marker trajectories.

A 4th-order Butterworth low-pass applied forward and backward (SciPy ``filtfilt``: zero phase
lag, effective order 8), per marker and coordinate, on every run of consecutive finite samples
long enough for the filter's padding (``3 * (order + 1)`` samples); shorter runs and gaps are
left as they are. The UE ADL database filtered its processed angles with the same filter at
10 Hz (README); filtering the markers at that cut-off removes the single-frame glitches of the
raw trajectories (a hand-cluster marker jumping by a few millimetres tilts the hand frame by
5-10 degrees for one frame) without delaying the movement.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.exceptions import DataFormatError

from .gaps import gap_runs

Array = NDArray[np.float64]

#: Filter order of the Butterworth design (before the forward-backward pass doubles it).
ORDER = 4


def lowpass(positions: Array, rate: float, cutoff: float, order: int = ORDER) -> Array:
    """Low-pass (N, M, 3) marker positions sampled at ``rate`` [Hz] with ``cutoff`` [Hz].

    Raises:
        DataFormatError: Wrong shape or a cut-off not below the Nyquist frequency.
    """
    from scipy.signal import butter, filtfilt

    pos = np.array(positions, dtype=float)
    if pos.ndim != 3 or pos.shape[2] != 3:
        raise DataFormatError("lowpass", f"positions must be (N, M, 3), got {pos.shape}")
    if not (0.0 < cutoff < 0.5 * rate):
        raise DataFormatError(
            "lowpass", f"cut-off {cutoff} Hz must lie in (0, {0.5 * rate}) Hz (Nyquist)"
        )
    b, a = butter(order, cutoff / (0.5 * rate))
    pad = 3 * (max(len(a), len(b)))
    finite = np.all(np.isfinite(pos), axis=-1)
    for j in range(pos.shape[1]):
        for start, stop in gap_runs(finite[:, j]):
            if stop - start > pad:
                pos[start:stop, j] = filtfilt(b, a, pos[start:stop, j], axis=0)
    return pos
