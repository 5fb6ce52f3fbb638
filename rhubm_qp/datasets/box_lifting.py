"""The pyomeca/IRSST box-lifting trial (c3d read through ezc3d) as measured joint angles.

One standing participant lifting a box (``markers_analogs.c3d``, 580 frames at 100 Hz), with
pelvis and thorax markers: the torso joints are the thorax relative to the pelvis, computed from
them (:mod:`rhubm_qp.datasets.mocap.anatomical`); no static trial, no anthropometrics (lengths from
the trial's joint centres, height and mass defaults, stated in ``motion.subject_info``).
"""

from __future__ import annotations

from pathlib import Path

from rhubm_qp.datasets.io import read_c3d
from rhubm_qp.datasets.mocap import BOX_LIFTING, FitWeights
from rhubm_qp.datasets.mocap.anatomical import AnatomicalMotion, measure_anatomical
from rhubm_qp.datasets.mocap.fit import TorsoMode

#: The trial's file name in the shared data folder.
C3D_NAME = "markers_analogs.c3d"


def load_box_lifting(
    path: str | Path,
    torso: TorsoMode = "fixed",
    weights: FitWeights | None = None,
    lowpass_hz: float | None = 10.0,
) -> AnatomicalMotion:
    """Measured joint angles of the box-lifting c3d.

    Args:
        path: The c3d file, or the folder holding ``markers_analogs.c3d``.
        torso: ``"fixed"`` (default): torso joints = thorax-in-pelvis angles; ``"prior"``: let
            them deviate to carry the shoulder toward the GH centre.
        weights: Fit weights.
        lowpass_hz: Marker low-pass cut-off [Hz] or None.

    Raises:
        DataFormatError: The file is not a readable c3d.
        MissingMarkerError: A marker of the set is absent.
    """
    p = Path(path)
    if p.is_dir():
        p = p / C3D_NAME
    trial = read_c3d(p)
    return measure_anatomical(
        trial, BOX_LIFTING, weights=weights, torso=torso, lowpass_hz=lowpass_hz
    )
