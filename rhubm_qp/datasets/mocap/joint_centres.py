"""Joint centres: elbow and wrist from landmarks, the glenohumeral centre functionally.

* **Elbow** = midpoint of the lateral and medial epicondyles; **wrist** = midpoint of the radial
  and ulnar styloids (ISB, Wu et al. 2005).
* **Shoulder (glenohumeral) centre**: SCoRE (Ehrig et al. 2006, "A survey of formal methods for
  determining the centre of rotation of ball joints", J Biomech 39:2798), the point fixed in
  both the acromion cluster (frame a) and the upper-arm cluster (frame b) over a movement trial:
  ``min over (c_a, c_b) of sum_t |R_a(t) c_a + t_a(t) - R_b(t) c_b - t_b(t)|^2``, linear least
  squares in the six unknowns. The acromion cluster is the right partner: the GH centre is
  fixed in the scapula, which the acromion cluster follows, so the estimate moves with the
  shoulder girdle (elevation, protraction) as the real joint does.

  Why functional and not a regression: the regressions that place the GH centre from scapular
  landmarks (Meskers et al. 1998) need the angulus acromialis, trigonum and angulus inferior,
  which this marker set does not have, and those from the acromion marker alone carry 2-3 cm
  errors. SCoRE's weakness is a movement that turns about one axis only (then the centre along
  that axis is undetermined); the solution is therefore regularised (Tikhonov) toward an
  anatomical prior, the greater tubercle moved :data:`TUBERCLE_TO_GH` = 25 mm medially (the
  humeral head's radius of curvature is 22-25 mm and the greater tubercle lies on its lateral
  surface), so that an undetermined direction takes the prior value while every direction the
  movement determines follows the data. The weight (:data:`SCORE_PRIOR_WEIGHT`) is 1e-3 of the
  data's mean curvature: negligible in well-excited directions.

  Measured on the UE ADL data (SCoRE pooled over each participant's eight trials): the centre
  lies 48-74 mm below the acromion cluster's centre, 0-33 mm in front of it and 3-26 mm
  lateral, and 50-64 mm below the tubercle marker (so the prior, at the tubercle's height, is
  used only where the movement says nothing); the two clusters' predictions of it agree to
  4.5-10.6 mm RMS, and its distance to the elbow centre varies by 3.0 mm (mean within-trial
  standard deviation; 3.9 mm for a point 60 mm straight below the acromion cluster, 14 mm for
  the prior). Per frame the centre is the mean of the two clusters' predictions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.exceptions import DataFormatError

Array = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Medial offset of the GH centre from the greater tubercle [m] (the prior; module docstring).
TUBERCLE_TO_GH = 0.025
#: Weight of the prior relative to the mean eigenvalue of the SCoRE normal matrix.
SCORE_PRIOR_WEIGHT = 1e-3
#: Minimum number of valid frames for SCoRE.
MIN_SCORE_FRAMES = 20


def midpoint(a: Array, b: Array) -> Array:
    """Midpoint of two points or trajectories [m] (NaN propagates)."""
    return 0.5 * (np.asarray(a, dtype=float) + np.asarray(b, dtype=float))


@dataclass(frozen=True)
class ScoreResult:
    """A SCoRE centre of rotation.

    Attributes:
        centre_a: The centre in the reference coordinates of cluster a [m].
        centre_b: The centre in the reference coordinates of cluster b [m].
        rms: RMS distance between the two clusters' predictions over the frames used [m].
        n_frames: Frames used.
        singular_values: Of the (unregularised) 6x6 normal matrix, ascending: a small first
            value means a direction the movement does not determine.
    """

    centre_a: Array
    centre_b: Array
    rms: float
    n_frames: int
    singular_values: Array


def score_centre(
    rot_a: Array,
    trans_a: Array,
    rot_b: Array,
    trans_b: Array,
    prior: Array,
    prior_weight: float = SCORE_PRIOR_WEIGHT,
) -> ScoreResult:
    """The SCoRE centre of two rigid bodies' relative motion, regularised toward ``prior``.

    Args:
        rot_a, trans_a: (N, 3, 3), (N, 3) poses of body a's reference frame (NaN = invalid).
        rot_b, trans_b: The same for body b.
        prior: (3,) the prior centre in *both* reference frames [m] (the two clusters'
            reference coordinates coincide: both are the static trial's lab coordinates).
        prior_weight: Tikhonov weight relative to the mean eigenvalue of ``A^T A``.

    Returns:
        The centre in each body's reference coordinates.

    Raises:
        DataFormatError: Fewer than :data:`MIN_SCORE_FRAMES` frames where both poses are valid.
    """
    ok = (
        np.all(np.isfinite(rot_a), axis=(1, 2))
        & np.all(np.isfinite(rot_b), axis=(1, 2))
        & np.all(np.isfinite(trans_a), axis=1)
        & np.all(np.isfinite(trans_b), axis=1)
    )
    n = int(ok.sum())
    if n < MIN_SCORE_FRAMES:
        raise DataFormatError(
            "score_centre",
            f"{n} frames with both clusters visible; SCoRE needs at least {MIN_SCORE_FRAMES}",
        )
    p = np.asarray(prior, dtype=float)
    ra, rb = rot_a[ok], rot_b[ok]
    # Unknowns: deviations from the prior, x = [c_a - p, c_b - p].
    a_mat = np.concatenate([ra, -rb], axis=2).reshape(3 * n, 6)
    rhs = (trans_b[ok] - trans_a[ok] - np.einsum("nij,j->ni", ra - rb, p)).reshape(3 * n)
    normal = a_mat.T @ a_mat
    eig = np.linalg.eigvalsh(normal)
    lam = prior_weight * float(np.mean(eig))
    x = np.linalg.solve(normal + lam * np.eye(6), a_mat.T @ rhs)
    resid = (a_mat @ x - rhs).reshape(n, 3)
    return ScoreResult(
        centre_a=p + x[:3],
        centre_b=p + x[3:],
        rms=float(np.sqrt(np.mean(np.sum(resid**2, axis=1)))),
        n_frames=n,
        singular_values=np.sqrt(np.maximum(eig, 0.0)),
    )


def gh_prior(greater_tubercle: Array, lateral_axis: Array) -> Array:
    """The anatomical GH prior: the greater tubercle moved 25 mm medially [m].

    Args:
        greater_tubercle: (3,) the tubercle [m].
        lateral_axis: (3,) unit vector pointing laterally (the thorax's right for the right arm).
    """
    axis = np.asarray(lateral_axis, dtype=float)
    return np.asarray(greater_tubercle, dtype=float) - TUBERCLE_TO_GH * axis / np.linalg.norm(axis)
