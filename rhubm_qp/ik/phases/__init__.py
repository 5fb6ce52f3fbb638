"""Phase schedules: which criterion dominates which part of a task (dissertation 6.2).

A schedule is data, one TOML file per task in this folder (``available_schedules()`` lists
them)::

    name = "drinking"
    description = "Drinking from a cup (dissertation 3.7.3, 6.2.2)"
    payload = "cup"            # a Table 3.3 object, a mass [kg], or "none"

    [[phases]]
    name = "P1"
    description = "reach from rest and grasp the cup"
    start = 0.0                # fraction of the trial, 0..1
    end = 0.2
    criterion = "LM"           # LM, AM, LVR, AVR, LMA, AMA, GL or "none"

Phases are given either all as fractions (``start``/``end``) or all as frames
(``start_frame``/``end_frame``, end exclusive; the last ``end_frame`` may be left out: to the
end of the trial). They must be contiguous and cover the whole trial. Optional top-level keys:
``source``, ``notes``; per phase: ``description``. Any other key is an error (a typo would
otherwise be ignored).

The shipped files use equal fractions: the dissertation's phase markers were set per subject
and are not published, and the UE ADL database has none. :meth:`Schedule.with_frames` puts a
trial's own phase markers in.

**Phases from the motion.** ``segmentation = "drink"`` (a rule of :data:`RULES`, one per UE ADL
task) makes a schedule find each trial's phases in the hand's kinematics
(:mod:`rhubm_qp.ik.phases.rules`, :func:`segment`); its phases must then be the rule's, and its
fractions are the fallback for a trial the rule cannot read (:func:`schedule_for_trial`). The
optional ``[analysis]`` table records how a learned schedule was made (``rhubm-qp analyse
dominance`` writes both); :func:`write_schedule` writes any schedule back to TOML.
"""

from __future__ import annotations

from rhubm_qp.ik.phases.loader import SCHEDULE_DIR as SCHEDULE_DIR  # re-exported: the files' folder
from rhubm_qp.ik.phases.loader import available_schedules, load_schedule
from rhubm_qp.ik.phases.rules import RULES, SegmentationRule, schedule_for_trial, segment
from rhubm_qp.ik.phases.schedule import FramePhases, Phase, Schedule
from rhubm_qp.ik.phases.segmentation import HandKinematics, Segmentation, hand_kinematics
from rhubm_qp.ik.phases.writer import schedule_toml, write_schedule

__all__ = [
    "RULES",
    "FramePhases",
    "HandKinematics",
    "Phase",
    "Schedule",
    "Segmentation",
    "SegmentationRule",
    "available_schedules",
    "hand_kinematics",
    "load_schedule",
    "schedule_for_trial",
    "schedule_toml",
    "segment",
    "write_schedule",
]
