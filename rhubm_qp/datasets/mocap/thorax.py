"""The thorax cluster's reference shape: taken from each movement trial's own first frames.

**The problem.** No marker but the sternum sits on the trunk, so the thorax "cluster" is the
sternum marker plus the *contralateral* acromion cluster (the markers the moving arm does not
carry). That is not a rigid body: the other shoulder girdle moves against the sternum. Fitted
to its static-trial shape, the cluster fits with an RMS that is constant over a trial and set by
how differently the other shoulder sits in the static trial than in the movement trial: 3-15 mm
on the shipped UE ADL trials, 14-16 mm in *every* trial of some other participants, where a
fixed 15 mm cut flagged whole trials.

**The choice.** Each movement trial gets its own thorax reference: the cluster's mean shape over
the trial's first :data:`SHAPE_FRAMES` frames with a fitted pose (the participant sits still with
the hand at the start position), found by generalised Procrustes: fit the static shape to
those frames, map every visible marker back into reference coordinates through its frame's
pose, average per marker, and repeat with the new shape. It stays in the static trial's
coordinates (the first fit aligns it), so the calibration's thorax frame is carried as before.
The trunk angles are measured from the trial's start anyway (:mod:`rhubm_qp.datasets.mocap.base`),
so only the shape within the trial must hold, not the static one; the fit's RMS then measures
how far the other shoulder moves against the sternum *during* the trial.

**Measured alternatives** (``python benchmarks/thorax_alternatives.py``: the 128 shipped
trials, both arms; medians over trials, worst trial in brackets; "turn": the largest angle of
the thorax from its start orientation during the trial, where the trunk was held still by
instruction; "3 cm": the contralateral acromion cluster moved 3 cm laterally in the static
trial only):

=======================================  ===========  =======  ============  ===============
thorax                                   RMS [mm]     > 15 mm  turn [deg]    3 cm: failed
=======================================  ===========  =======  ============  ===============
static shape (the former default)        7.2 (14.9)   17 %     3.9 (19.5)    83 of 128
shape of the trial's first 20 frames     0.8 (4.0)    0        3.9 (19.7)    0 (0.00 deg)
mean shape over the whole trial          0.5 (1.4)    0        3.9 (19.7)    0 (0.00 deg)
static shape, sternum weighted x4        7.2 (14.9)   17 %     3.9 (19.6)    83 of 128
frame from sternum + both acromion       -            0        10.0 (24.6)   0
centroids (no fit)
=======================================  ===========  =======  ============  ===============

("> 15 mm": the worst trial's share of frames above the former fixed cut: ADL002 left comb
hair 2; "failed": trials whose every frame would be above it.) Weighting the sternum cannot
help: the other shoulder's four markers move together, so a rigid displacement of that
sub-cluster stays in the residual whatever the weights. The centroid frame needs no shape but
turns with the *moving* arm's girdle (the acromion it reads rises with the arm): its trunk
turns 2.6 times as far. The whole-trial mean fits a little better than the start but makes the
shape depend on the whole movement and costs a fit of every frame; the start is where the
trunk's zero and the base frame are defined anyway (:mod:`~rhubm_qp.datasets.mocap.base`). The arm's
residuals hardly depend on the choice (elbow / wrist / shoulder medians 5.4 / 8.9 / 3.8 mm on
the right arms, 5.5 / 9.7 / 3.5 mm on the left, within 0.4 mm for every alternative; measured
with the former fixed cut, through the whole pipeline): the fit follows the
segment vectors (:mod:`~rhubm_qp.datasets.mocap.residuals`), and the thorax only gives the torso
prior and the base frame. Load time is the same (``python benchmarks/bench_load.py``: 0.999 of the
static shape's).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import NDArray

from .rigid import rigid_fit

Array = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: How the thorax cluster's reference shape is found: ``"trial"`` (default: the trial's own
#: first frames), ``"static"`` (the static trial's shape, the former behaviour).
ThoraxShape = Literal["trial", "static"]

#: Frames at the trial's start whose mean shape is the thorax reference.
SHAPE_FRAMES = 20
#: Procrustes iterations (the second changes the shape by < 0.01 mm on the shipped trials).
SHAPE_ITERATIONS = 2


def trial_shape(
    reference: Array,
    measured: Array,
    frames: int = SHAPE_FRAMES,
    iterations: int = SHAPE_ITERATIONS,
) -> Array:
    """The cluster's mean shape over the first ``frames`` frames where its pose is defined.

    Args:
        reference: (M, 3) the static shape [m], used to start and for any marker not seen in
            those frames.
        measured: (N, M, 3) marker positions [m], NaN where missing.
        frames: How many posed frames define the shape.
        iterations: Procrustes passes.

    Returns:
        (M, 3) shape in the static shape's coordinates [m]; the static shape itself when no
        frame has a defined pose.
    """
    shape = np.array(reference, dtype=float)
    meas = np.asarray(measured, dtype=float)
    # Only the start is fitted: the first frames with three visible markers, twice as many as
    # needed in case some are collinear.
    seen3 = np.flatnonzero(np.all(np.isfinite(meas), axis=-1).sum(axis=1) >= 3)
    start = meas[seen3[: 2 * frames]]
    for _ in range(iterations):
        fit = rigid_fit(shape, start)
        idx = np.flatnonzero(fit.valid)[:frames]
        if idx.size == 0:
            return shape
        local = np.einsum(
            "nji,nmj->nmi", fit.rotation[idx], start[idx] - fit.translation[idx, None, :]
        )
        seen = np.all(np.isfinite(local), axis=-1)
        count = seen.sum(axis=0)
        total = np.where(seen[..., None], local, 0.0).sum(axis=0)
        shape = np.where((count > 0)[:, None], total / np.maximum(count, 1)[:, None], shape)
    return shape
