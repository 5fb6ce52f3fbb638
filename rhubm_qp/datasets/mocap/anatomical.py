"""Joint angles from a marker set with anatomical markers in every frame (no static trial).

For the pyomeca/IRSST box-lifting c3d (:data:`~rhubm_qp.datasets.mocap.markersets.BOX_LIFTING`):

* frames built directly from anatomical markers each frame (:mod:`rhubm_qp.datasets.mocap.frames`):
  pelvis (ISB, ASIS/PSIS), thorax (ISB, with STER for IJ, XIPH for PX, T1 for C7 and T10 for
  T8), humerus (GH, epicondyles), forearm (elbow centre, styloids), hand (wrist centre, the
  midpoint of the second and fifth metacarpal markers ``INDEX``/``LASTC``, lateral from
  ``LASTC`` to ``INDEX``);
* the GH centre by SCoRE between the acromion/scapula markers and the humerus markers (each a
  rigid cluster, both with their reference shape from the first frame where both are fully
  visible), regularised toward the acromion-tip marker moved 50 mm down the thorax's long axis
  (the acromion lies about that far above the humeral head centre), and predicted per frame as
  the mean of the two clusters' predictions;
* the model's base frame is the **pelvis** frame, moving with it, so that the torso joints are
  the thorax relative to the pelvis, read in the model's sequence; the lumbar base sits at the
  constant point of the pelvis frame that puts the model's shoulder on the GH centre on average
  (least squares over the trial);
* segment lengths are the trial's median joint-centre distances; no height or mass is known,
  so they take the defaults of :func:`~rhubm_qp.body.subject_from_data.subject_from_static`.

The torso joints are held at the measured thorax-pelvis angles (``torso="fixed"``) by default:
here the trunk is measured, so the torso does not absorb the girdle motion; with the pelvis and
thorax ISB frames there is no neutral-posture offset correction (there is no static trial), so
torso flexion carries the standing offset between the two frames' long axes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.conventions import torso_rotation_matrix
from rhubm_qp.body.model import UpperBodyModel
from rhubm_qp.body.subject_from_data import SubjectFromData, subject_from_static
from rhubm_qp.datasets.io import MarkerTrial
from rhubm_qp.exceptions import DataFormatError

from . import frames as fr
from .base import torso_angles
from .filtering import lowpass
from .fit import ModelFit, TorsoMode, fit_model
from .gaps import MAX_GAP_FRAMES, fill_gaps
from .joint_centres import ScoreResult, midpoint, score_centre
from .markersets import AnatomicalMarkerSet
from .residuals import FitWeights
from .rigid import rigid_fit
from .targets import FitTargets

Array = NDArray[np.float64]

#: Acromion-tip marker to GH centre along the thorax's long axis, for the SCoRE prior [m].
ACROMION_TO_GH = 0.05


@dataclass(frozen=True, eq=False)
class AnatomicalMotion:
    """Joint angles measured from anatomical markers.

    Attributes:
        time: (N,) [s].
        q: (N, 10) [rad].
        flags: (N,) True where unreliable.
        fit: Residuals per frame.
        subject_info: The subject built from the trial's lengths and defaults.
        model: Its model.
        targets: What was fitted (pelvis/base frame).
        torso_measured: (N, 3) thorax-in-pelvis angles [rad].
        pelvis: (N, 4, 4) pose of the base (pelvis) frame in the lab.
        score: The GH centre's SCoRE result.
    """

    time: Array
    q: Array
    flags: NDArray[np.bool_]
    fit: ModelFit
    subject_info: SubjectFromData
    model: UpperBodyModel
    targets: FitTargets
    torso_measured: Array
    pelvis: Array
    score: ScoreResult


def measure_anatomical(
    trial: MarkerTrial,
    markerset: AnatomicalMarkerSet,
    weights: FitWeights | None = None,
    torso: TorsoMode = "fixed",
    max_gap: int = MAX_GAP_FRAMES,
    lowpass_hz: float | None = 10.0,
    height: float | None = None,
    mass: float | None = None,
    name: str | None = None,
) -> AnatomicalMotion:
    """Measured joint angles of a trial with anatomical markers (module docstring).

    ``height`` [m], ``mass`` [kg] and ``name`` go to the subject (None: its defaults; the
    name defaults to the marker set's).

    Raises:
        MissingMarkerError: A marker of the set is absent.
        DataFormatError: A cluster is never visible, or SCoRE has too few frames.
    """
    names = markerset.markers
    trial.require(names)
    gaps = fill_gaps(trial.positions[:, [trial.index(n) for n in names]], max_gap=max_gap)
    pos = gaps.positions
    if lowpass_hz is not None:
        pos = lowpass(pos, trial.rate, lowpass_hz)
    p = {n: pos[:, i] for i, n in enumerate(names)}
    pel = fr.pelvis_frame(*(p[n] for n in markerset.pelvis))
    tho = fr.isb_thorax_frame(*(p[n] for n in markerset.thorax))

    acro = np.stack([p[n] for n in markerset.acromion], axis=1)
    hum = np.stack([p[n] for n in markerset.humerus], axis=1)
    both = np.flatnonzero(
        np.all(np.isfinite(acro), axis=(1, 2)) & np.all(np.isfinite(hum), axis=(1, 2))
    )
    if both.size == 0:
        raise DataFormatError(
            trial.source, "the acromion and humerus markers are never all visible"
        )
    k = int(both[0])  # both references from the same frame: a point has the same coordinates
    fit_a, fit_h = rigid_fit(acro[k], acro), rigid_fit(hum[k], hum)
    prior = p[markerset.acromion[0]][k] - ACROMION_TO_GH * tho[k][:, 1]
    score = score_centre(
        fit_a.rotation, fit_a.translation, fit_h.rotation, fit_h.translation, prior
    )
    gh = 0.5 * (fit_a.apply(score.centre_a) + fit_h.apply(score.centre_b))

    lat, med = (p[n] for n in markerset.epicondyles)
    rad, uln = (p[n] for n in markerset.styloids)
    index, little = (p[n] for n in markerset.hand[-2:])
    elbow, wrist = midpoint(lat, med), midpoint(rad, uln)
    mcp = midpoint(index, little)
    rot = {
        "humerus": fr.humerus_frame(gh, lat, med),
        "forearm": fr.forearm_frame(elbow, rad, uln),
        "hand": fr.hand_frame(wrist, mcp, index, little),
    }
    lengths = {
        "upper_arm": float(np.nanmedian(np.linalg.norm(gh - elbow, axis=1))),
        "forearm": float(np.nanmedian(np.linalg.norm(elbow - wrist, axis=1))),
        "hand": float(np.nanmedian(np.linalg.norm(mcp - wrist, axis=1))),
        "shoulder_offset": float(
            np.nanmedian(np.abs(np.einsum("ni,ni->n", gh - p[markerset.thorax[0]], tho[:, :, 2])))
        ),
    }
    info = subject_from_static(
        lengths, height=height, mass=mass, name=markerset.name if name is None else name
    )
    model = UpperBodyModel(info.subject)

    q_torso = torso_angles(np.einsum("nji,njk->nik", pel, tho))
    q_ref = np.zeros((trial.n_frames, 10))
    q_ref[:, :3] = np.nan_to_num(q_torso)
    s0 = model.landmarks(np.zeros(10))["shoulder"]
    asis_l, asis_r, psis_l, psis_r = (p[n] for n in markerset.pelvis)
    pelvis_origin_lab = midpoint(midpoint(asis_l, asis_r), midpoint(psis_l, psis_r))
    gh_pel = np.einsum("nji,nj->ni", pel, gh - pelvis_origin_lab)
    offset = np.nanmedian(gh_pel - torso_rotation_matrix(q_ref) @ s0, axis=0)
    origin = pelvis_origin_lab + np.einsum("nij,j->ni", pel, offset)

    def to_base(x: Array) -> Array:
        return np.einsum("nji,nj->ni", pel, x - origin)

    targets = FitTargets(
        shoulder=to_base(gh),
        elbow=to_base(elbow),
        wrist=to_base(wrist),
        rotations={k: np.einsum("nji,njk->nik", pel, v) for k, v in rot.items()},
        torso=q_torso,
    )
    unreliable = ~(fit_a.valid & fit_h.valid) | ~np.all(np.isfinite(q_torso), axis=1)
    fit = fit_model(model, targets, weights=weights, torso=torso, flags=unreliable)
    pose = np.zeros((trial.n_frames, 4, 4))
    pose[:, :3, :3] = pel
    pose[:, :3, 3] = origin
    pose[:, 3, 3] = 1.0
    return AnatomicalMotion(
        time=np.asarray(trial.time, dtype=float).copy(),
        q=fit.q,
        flags=fit.flags,
        fit=fit,
        subject_info=info,
        model=model,
        targets=targets,
        torso_measured=q_torso,
        pelvis=pose,
        score=score,
    )
