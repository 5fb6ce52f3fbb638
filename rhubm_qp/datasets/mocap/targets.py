"""What the model fit is fitted to: measured joint centres, segment frames and torso angles.

:class:`FitTargets` is the one record that the start (:mod:`~rhubm_qp.datasets.mocap.initial`), the
residuals (:mod:`~rhubm_qp.datasets.mocap.residuals`) and the solver
(:mod:`~rhubm_qp.datasets.mocap.fit`) read; it is made by
:func:`~rhubm_qp.datasets.mocap.base.fit_targets` from a trial's tracked segments, or by hand from
any other measurement in the model's base frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


@dataclass(frozen=True)
class FitTargets:
    """Measured quantities in the model's base frame (NaN where not measured).

    Attributes:
        shoulder: (N, 3) GH centre [m].
        elbow: (N, 3) elbow centre [m].
        wrist: (N, 3) wrist centre [m].
        rotations: ``humerus``, ``forearm``, ``hand`` -> (N, 3, 3) anatomical frames.
        torso: (N, 3) torso angles q1..q3 [rad] measured from the thorax (zeros if unknown).
    """

    shoulder: Array
    elbow: Array
    wrist: Array
    rotations: dict[str, Array]
    torso: Array

    @property
    def n_frames(self) -> int:
        """Number of frames N."""
        return int(self.elbow.shape[0])
