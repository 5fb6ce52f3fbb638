"""Segment masses, centres of mass and inertias in the DH body frames of the model.

Used by the MJCF (:mod:`rhubm_qp.body.mjcf`) and by the gravity load
(:mod:`rhubm_qp.criteria.gravity_load`); Table 3.4 mass fractions and Winter's (2009) centres
of mass and radii of gyration (:mod:`rhubm_qp.body.subject`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.joints import SEGMENT_FRAME
from rhubm_qp.body.subject import COM_FRACTIONS, GYRATION_FRACTIONS

if TYPE_CHECKING:
    from rhubm_qp.body.geometry import ChainGeometry
    from rhubm_qp.body.subject import Subject

Array = NDArray[np.float64]


def segment_inertials(
    geometry: ChainGeometry, subject: Subject
) -> Sequence[tuple[int, float, Array, Array]]:
    """(DH body index, mass [kg], COM in that body frame [m], diag inertia [kg m^2])."""
    masses = subject.segment_masses
    neutral = geometry.neutral_frames
    out = []
    lengths = subject.lengths
    specs = (
        (
            "torso",
            SEGMENT_FRAME["torso"],
            np.array([0.0, COM_FRACTIONS["torso"] * lengths["torso_height"], 0.0]),
            lengths["torso_height"],
        ),
        (
            "upper_arm",
            SEGMENT_FRAME["humerus"],
            np.array([0.0, (1.0 - COM_FRACTIONS["upper_arm"]) * lengths["upper_arm"], 0.0]),
            lengths["upper_arm"],
        ),
        (
            "forearm",
            SEGMENT_FRAME["forearm"],
            np.array([0.0, (1.0 - COM_FRACTIONS["forearm"]) * lengths["forearm"], 0.0]),
            lengths["forearm"],
        ),
        ("hand", SEGMENT_FRAME["hand"], np.array([0.0, -lengths["hand"], 0.0]), lengths["hand"]),
    )
    for seg, body, com_anat, length in specs:
        # Centre of mass: given in the segment's anatomical frame relative to the body origin
        # (torso: lumbar base; upper arm: elbow; forearm: wrist; hand: wrist).
        rot = neutral[body, :3, :3]  # anatomical (= base at q=0) -> DH body frame
        com = rot.T @ com_anat
        radius = GYRATION_FRACTIONS[seg] * length
        transverse = masses[seg] * radius**2
        axial_anat = np.array([transverse, 0.25 * transverse, transverse])
        # inertia diagonal in the anatomical frame; rotate to the body frame (axis-aligned)
        inertia_body = np.abs(rot.T) @ axial_anat
        out.append((body, masses[seg], com, inertia_body))
    return out
