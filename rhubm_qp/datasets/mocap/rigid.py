"""Least-squares rigid fit of a marker cluster, every frame at once.

For each frame the rotation ``R`` and translation ``t`` minimise
``sum_j w_j |R a_j + t - b_j|^2`` over the cluster's visible markers (``w_j = 1`` if visible,
0 if not), ``a_j`` the reference (static-trial) positions and ``b_j`` the measured ones. The
solution is the SVD one (Söderkvist and Wedin 1993, "Determining the movements of the skeleton
using well-configured markers", J Biomech 26:1473; the Kabsch/Arun construction):
centroids ``a_c, b_c`` of the visible markers, ``H = sum w (a - a_c)(b - b_c)^T = U S V^T``,
``R = V diag(1, 1, det(V U^T)) U^T``, ``t = b_c - R a_c``.

A frame is **not fitted** (``valid`` False, pose NaN) when fewer than three markers are visible,
or when the visible ones are (nearly) collinear, since then the rotation about their line is
unknown; it is flagged, never guessed. The per-frame RMS distance of the fitted reference to
the measured markers is returned so that a caller can flag deformed clusters (skin motion,
swapped labels).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.exceptions import DataFormatError

Array = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Smallest second singular value of the centred visible markers [m] for a defined rotation:
#: below it the markers lie on a line (within 1 mm).
MIN_SPREAD = 1e-3


@dataclass(frozen=True)
class RigidFit:
    """Pose of a cluster's reference frame in every frame.

    Attributes:
        rotation: (N, 3, 3) rotation from reference to measured coordinates; NaN where invalid.
        translation: (N, 3) [m]; NaN where invalid.
        rms: (N,) RMS marker residual of the fit [m]; NaN where invalid.
        n_visible: (N,) number of visible cluster markers.
        valid: (N,) True where the pose is determined (>= 3 non-collinear visible markers).
    """

    rotation: Array
    translation: Array
    rms: Array
    n_visible: NDArray[np.int64]
    valid: BoolArray

    def apply(self, points: Array) -> Array:
        """Map reference points (K, 3) or (3,) to measured coordinates, (N, K, 3) or (N, 3)."""
        p = np.asarray(points, dtype=float)
        if p.ndim == 1:
            return np.einsum("nij,j->ni", self.rotation, p) + self.translation
        return np.einsum("nij,kj->nki", self.rotation, p) + self.translation[:, None, :]


def rigid_fit(reference: Array, measured: Array, visible: BoolArray | None = None) -> RigidFit:
    """Fit a rigid cluster to measured markers in every frame (see the module docstring).

    Args:
        reference: (M, 3) marker positions in the reference frame [m], all finite.
        measured: (N, M, 3) measured positions [m]; NaN where a marker is missing.
        visible: (N, M) optional mask; defaults to the finite entries of ``measured``.

    Returns:
        The per-frame poses.

    Raises:
        DataFormatError: Shapes disagree, fewer than 3 reference markers, or a non-finite
            reference.
    """
    ref = np.asarray(reference, dtype=float)
    meas = np.asarray(measured, dtype=float)
    if ref.ndim != 2 or ref.shape[1] != 3 or ref.shape[0] < 3:
        raise DataFormatError("rigid_fit", f"reference must be (M >= 3, 3), got {ref.shape}")
    if not np.all(np.isfinite(ref)):
        raise DataFormatError("rigid_fit", "the reference cluster has non-finite coordinates")
    if meas.ndim != 3 or meas.shape[1:] != ref.shape:
        raise DataFormatError(
            "rigid_fit", f"measured must be (N, {ref.shape[0]}, 3), got {meas.shape}"
        )
    finite = np.all(np.isfinite(meas), axis=-1)
    vis = finite if visible is None else (np.asarray(visible, dtype=bool) & finite)
    w = vis.astype(float)  # (N, M)
    n_vis = vis.sum(axis=1)
    count = np.maximum(n_vis, 1)[:, None]
    b = np.where(vis[..., None], meas, 0.0)
    a_c = (w @ ref) / count  # (N, 3)
    b_c = b.sum(axis=1) / count
    a0 = (ref[None] - a_c[:, None]) * w[..., None]
    b0 = (b - b_c[:, None]) * w[..., None]
    h = np.einsum("nmi,nmj->nij", a0, b0)  # (N, 3, 3)
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(vt.transpose(0, 2, 1) @ u.transpose(0, 2, 1)))
    d[d == 0] = 1.0
    fix = np.ones((len(d), 3))
    fix[:, 2] = d
    rot = (vt.transpose(0, 2, 1) * fix[:, None, :]) @ u.transpose(0, 2, 1)
    trans = b_c - np.einsum("nij,nj->ni", rot, a_c)
    # Spread of the visible reference markers: second singular value of their centred coords.
    spread = np.linalg.svd(a0, compute_uv=False)[:, 1] / np.sqrt(count[:, 0])
    valid = (n_vis >= 3) & (spread > MIN_SPREAD)
    fitted = np.einsum("nij,mj->nmi", rot, ref) + trans[:, None, :]
    sq = np.where(vis, np.sum((fitted - np.where(vis[..., None], meas, 0.0)) ** 2, axis=-1), 0.0)
    rms = np.sqrt(sq.sum(axis=1) / count[:, 0])
    rot[~valid] = np.nan
    trans[~valid] = np.nan
    rms[~valid] = np.nan
    return RigidFit(rotation=rot, translation=trans, rms=rms, n_visible=n_vis, valid=valid)
