"""The UE ADL database (seated activities of daily living, Vicon CSV), either arm.

* :mod:`~.layout` -- which participants, sides, tasks and trials are on disk;
* :mod:`~.participant` -- one participant's arm once: calibration, SCoRE, subject (a left arm
  read mirrored, as a right arm);
* :mod:`~.view` -- :class:`UEADL`: trials of measured joint angles.
"""

from __future__ import annotations

from ..trials import DatasetError, MissingStaticTrialError, ParticipantSetup, TrialFile, UEADLTrial
from .layout import SIDES, TASKS, Layout, Side
from .participant import build_setup, read_trial
from .view import LOWPASS_HZ, UEADL

__all__ = [
    "LOWPASS_HZ",
    "SIDES",
    "TASKS",
    "UEADL",
    "DatasetError",
    "Layout",
    "MissingStaticTrialError",
    "ParticipantSetup",
    "Side",
    "TrialFile",
    "UEADLTrial",
    "build_setup",
    "read_trial",
]
