"""Dataset views: real motion-capture databases as trials of measured joint angles.

* :class:`UEADL` -- the UE ADL database (seated activities of daily living, Vicon CSV).
* :func:`load_box_lifting` -- the pyomeca/IRSST box-lifting c3d (pelvis and thorax markers).
* :class:`MotFolder` -- ``.mot`` joint-angle files with a ``subjects.csv``.
* :func:`open_dataset` -- the right view of a folder, cached per process.
* :mod:`~rhubm_qp.datasets.trial_cache` -- the measured-trial cache (plain ``.npz`` and JSON,
  checked by SHA-256; never a pickle).
"""

from __future__ import annotations

from .box_lifting import load_box_lifting
from .mot_folder import MotFolder, MotTrial
from .processed import Alignment, align_processed, elbow_correlation, finger_speed
from .registry import open_dataset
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
    "MotFolder",
    "MotTrial",
    "ParticipantSetup",
    "TrialFile",
    "UEADLTrial",
    "align_processed",
    "elbow_correlation",
    "finger_speed",
    "load_box_lifting",
    "open_dataset",
]
