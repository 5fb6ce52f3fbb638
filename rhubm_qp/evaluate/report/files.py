"""The summary's *Files* section: every file of the report folder, what it holds, its columns
and their units.

The list is made from the folder itself once everything else is written (so no file is left
out, and none is listed that is not there); each file is described by the first pattern of
:data:`FILE_KINDS` its relative path matches. ``summary.md`` is listed too.
"""

from __future__ import annotations

import fnmatch
from pathlib import Path
from typing import Any

#: (pattern of the path relative to the report folder, description) in the order listed.
FILE_KINDS: tuple[tuple[str, str], ...] = (
    (
        "summary.md",
        "this summary.",
    ),
    (
        "rms.csv",
        "one row per participant, side, task, trial, method and joint. Columns: `participant`, "
        "`side` (R/L), `task`, `trial` (number), `method` (label), `joint`, `rms_deg` (RMS error "
        "of the joint angle against the measured one over the trial's reliable frames [deg], "
        "eq. 6.21 of Trivedi's dissertation), `training_data` (1: the participant is one the "
        "method learned from, the number is training error), `included` (1: the trial counts "
        "in the means, at least the reliable share of measured frames).",
    ),
    (
        "measures.csv",
        "one row per trial and method. Columns: `participant`, `side`, `task`, `trial`, "
        "`method`; `arm_rms_deg` (mean RMS of the 7 arm joints [deg]); `elbow_rms_mm` (RMS "
        "distance of the elbow centre from the measured one [mm]); `swivel_rms_deg` (RMS "
        "error of the arm plane's rotation about the shoulder-wrist axis [deg]); `wrist_rms_mm` "
        "(RMS distance of the wrist centre from the measured one [mm]); "
        "`humerus_orientation_deg`, `forearm_orientation_deg`, `hand_orientation_deg` (RMS "
        "of the geodesic angle between the measured and predicted orientations of the "
        "segment relative to the thorax [deg]: independent of the angle sequence, defined at "
        "the hanging-arm singularity); "
        "`largest_joint_change_deg`, `largest_change_joint`, `largest_change_frame` (the "
        "largest change of one joint between two frames [deg], which joint, which frame); "
        "`frames_over_speed` (frames with a joint faster than its velocity limit); "
        "`frames_outside_limits` (frames outside the method's own joint limits, see `limits`); "
        "`frames_not_converged`, `frames` (frames tracked); `rajagopal_hand_median_deg`, "
        "`rajagopal_hand_max_deg`, `rajagopal_forearm_median_deg`, "
        "`rajagopal_forearm_max_deg` (hand-orientation and forearm-direction error that "
        "Rajagopal2016.osim's clamping and locked wrist cause, median and max over the frames "
        "[deg]); `limits` (the method's joint limits: `Table 3.8` of Trivedi's dissertation, "
        "`anatomical` or `subject`); "
        "`training_data`, `included` (as in `rms.csv`).",
    ),
    (
        "frames.csv",
        "one row per trial, method and frame. Columns: `participant`, `side`, `task`, "
        "`trial`, `method`, `frame` (index from 0), `time_s` [s], `measured_flag` (1: the "
        "marker pipeline flagged the measured frame, it is left out of the RMS), `converged` "
        "(1: the hand reached the target within the tolerance), `flagged` (1: not converged, "
        "or a fallback or failed step), `position_error_mm` (palm position error [mm]), "
        "`angle_error_deg` (hand orientation error [deg]), `iterations`, `joint_change_deg` "
        "(the largest joint change from the previous frame [deg]), `speed_ratio` (the "
        "largest joint speed over its velocity limit; above 1 too fast), `outside_limits` "
        "(1: outside the method's joint limits), `training_data` (as in `rms.csv`). NaN: "
        "not tracked.",
    ),
    (
        "fit.csv",
        "the marker fit of the measured angles, one row per trial. Columns: `participant`, "
        "`side`, `task`, `trial`, `elbow_median_mm`, `wrist_median_mm`, `shoulder_median_mm` "
        "(median distance between the joint centre the markers give and where the model "
        "posed at the measured angles puts it [mm]), `hand_angle_median_deg` (median angle "
        "between the markers' hand frame and the model's [deg]), `flagged_frames`, `frames`, "
        "`included`.",
    ),
    (
        "model_*.osim",
        "the participant's chain for OpenSim 4 (one coordinate per joint, named as the "
        "joints, in radians; lengths in metres); plays the `mot/*_rhubm.mot` files exactly.",
    ),
    (
        "model.xml",
        "the chain of the report's first participant (sorted; the only one in a report of "
        "one person) for MuJoCo, a copy of their `model_<participant>.xml`: "
        "`python -m mujoco.viewer --mjcf=model.xml`.",
    ),
    (
        "model_*.xml",
        "the same chain for MuJoCo (MJCF: one hinge per joint, `qpos` = the joint angles "
        "[rad]; lengths in metres).",
    ),
    (
        "mot/*_rhubm.mot",
        "OpenSim motion (time [s], then the chain's 10 joint angles [deg]) of one series "
        "(`measured` or a method) of one trial, for `model_<participant>.osim`; the header "
        "names the series' joint limits and the frames outside them.",
    ),
    (
        "mot/*.mot",
        "OpenSim motion (time [s], then 10 Rajagopal 2016 coordinates [deg]: `lumbar_*`, and "
        "`arm_flex`, `arm_add`, `arm_rot`, `elbow_flex`, `pro_sup`, `wrist_flex`, `wrist_dev` "
        "with `_r` for a right arm, `_l` for a left arm) of one series of one trial, for "
        "`Rajagopal2016.osim`; the header lists what that model clamps.",
    ),
    (
        "figures/rms_*.png",
        "RMS error per joint of one task [deg]: a bar per method at the mean over the "
        "trials, a dot per trial; the legend gives each method's mean of the 7 arm joints "
        "(the table's last row).",
    ),
    (
        "figures/trajectories_*.png",
        "the measured (grey) and each method's joint angles [deg] over time [s] of one trial.",
    ),
    (
        "animations/*",
        "stick-figure video of one trial: the measured arm grey, each method in its colour, "
        "front and side views (lengths [m]), and each method's per-frame joint error [deg].",
    ),
    (
        "schedules/*",
        "phase schedules (TOML).",
    ),
)


def describe(relative: str) -> str:
    """The description of a report file by its path relative to the folder (POSIX), or a
    plain "other file" for one no pattern matches."""
    for pattern, text in FILE_KINDS:
        if fnmatch.fnmatchcase(relative, pattern):
            return text
    return "other file."


def files_section(out: Path, evaluation: Any = None) -> list[str]:
    """Markdown lines of the *Files* section: every file under ``out``, grouped by kind (one
    line per kind with every file of it), plus ``summary.md``."""
    found = sorted(p.relative_to(out).as_posix() for p in Path(out).rglob("*") if p.is_file())
    if "summary.md" not in found:
        found.insert(0, "summary.md")
    groups: dict[str, list[str]] = {}
    for rel in found:
        kind = next((pat for pat, _ in FILE_KINDS if fnmatch.fnmatchcase(rel, pat)), rel)
        groups.setdefault(kind, []).append(rel)
    lines = [
        "## Files",
        "",
        "Every file of this folder, what it holds, its columns and their units (angles in "
        "degrees unless said otherwise):",
        "",
    ]
    order = [pat for pat, _ in FILE_KINDS]
    for kind in sorted(groups, key=lambda k: order.index(k) if k in order else len(order)):
        names = groups[kind]
        lines.append(f"- {', '.join(f'`{n}`' for n in names)}: {describe(names[0])}")
    lines.append("")
    return lines


__all__ = ["FILE_KINDS", "describe", "files_section"]
