"""Dataset views: real motion-capture databases as trials of measured joint angles.

* :class:`UEADL` -- the UE ADL database (seated activities of daily living, Vicon CSV).
* :func:`load_box_lifting` -- the pyomeca/IRSST box-lifting c3d (pelvis and thorax markers).
"""

from __future__ import annotations

from .box_lifting import load_box_lifting
from .processed import Alignment, align_processed, elbow_correlation, finger_speed
from .ue_adl import (
    TASKS,
    UEADL,
    DatasetError,
    MissingStaticTrialError,
    ParticipantSetup,
    TrialFile,
    UEADLTrial,
)

__all__ = [
    "TASKS",
    "UEADL",
    "Alignment",
    "DatasetError",
    "MissingStaticTrialError",
    "ParticipantSetup",
    "TrialFile",
    "UEADLTrial",
    "align_processed",
    "elbow_correlation",
    "finger_speed",
    "load_box_lifting",
]
