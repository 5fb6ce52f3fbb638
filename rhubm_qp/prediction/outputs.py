"""The folder ``rhubm-qp predict`` writes (:func:`write_prediction`).

=========================  ==================================================================
file                       content
=========================  ==================================================================
``angles.csv``             ``time`` [s] and :data:`rhubm_qp.body.joints.JOINT_NAMES` [rad] per
                           frame (the right-arm model's angles; a left arm's in the same
                           anatomical sense, as ``evaluate`` reports it)
``hand.csv``               the target and the achieved palm centre [m] and hand quaternion
                           (scalar first) in the frame the path was given in (a left hand
                           un-mirrored), ``position_error_mm``, ``angle_error_deg`` (empty for
                           a position-only path), ``converged``, ``reachable``, ``status``
``model.osim``             the person's chain for OpenSim (coordinates = the angles); a left
                           arm is drawn as its mirror image, a right arm
``prediction_rhubm.mot``   the angles in that model's coordinates (plays back exactly)
``prediction.mot``         the angles as Rajagopal 2016 coordinates
                           (:mod:`rhubm_qp.evaluate.report.opensim_files`)
``model.xml``              the chain as MJCF (``qpos`` = the angles)
``summary.md``             the person, the method, converged frames, joints at a limit, peak
                           joint speeds, the largest per-frame change, what was estimated
``animation.mp4``          (``--figures summary|all``) the predicted arm as a stick figure,
                           front and side, with the target palm path
``angles.png``             (``--figures summary|all``) the joint angles over time
``hand_error.png``         (``--figures all``) the hand position and orientation error per frame
=========================  ==================================================================
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.joints import JOINT_NAMES
from rhubm_qp.prediction.hand_input import matrix_to_quaternion

Array = NDArray[np.float64]

#: A joint is "at a limit" in a frame within this of its bound [deg].
AT_LIMIT_DEG = 0.5
FIGURE_CHOICES = ("none", "summary", "all")


def method_ranges(prediction: Any) -> tuple[Array, Array, str]:
    """The joint limits the method holds (its own, e.g. ``qp_human``'s anatomical ones, else
    the model's Table 3.8): ``(lower, upper, name)``."""
    from rhubm_qp.body.anatomical_ranges import anatomical_ranges

    if prediction.method.split(":")[0] in ("qp_human", "wln_human"):
        r = anatomical_ranges()
        return np.asarray(r.lower), np.asarray(r.upper), "anatomical"
    return np.asarray(prediction.model.lower), np.asarray(prediction.model.upper), "model"


def speed_limits(prediction: Any) -> Array:
    """Joint speed limits [rad/s] (10,): the human ones (:mod:`rhubm_qp.body.joint_speeds`)."""
    from rhubm_qp.body.joint_speeds import human_speed_limits

    return np.asarray(human_speed_limits(), float)


def write_angles_csv(path: Path, time: Array, q: Array) -> None:
    lines = [",".join(["time", *JOINT_NAMES])]
    for t, row in zip(time, q, strict=True):
        lines.append(",".join(repr(float(v)) for v in (t, *row)))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def write_hand_table(path: Path, prediction: Any) -> None:
    achieved = prediction.hand_achieved
    qa = matrix_to_quaternion(achieved[:, :3, :3])
    target = prediction.hand
    qt = target.quaternions()
    pos_mm = prediction.position_error * 1000.0
    ang = np.rad2deg(prediction.angle_error)
    res = prediction.result
    header = ["time", "x", "y", "z", "qw", "qx", "qy", "qz"]
    header += [f"{c}_achieved" for c in ("x", "y", "z", "qw", "qx", "qy", "qz")]
    header += ["position_error_mm", "angle_error_deg", "converged", "reachable", "status"]
    lines = [",".join(header)]
    for k in range(target.n_frames):
        cells: list[str] = [repr(float(target.time[k]))]
        cells += [repr(float(v)) for v in target.position[k]]
        cells += [""] * 4 if qt is None else [repr(float(v)) for v in qt[k]]
        cells += [repr(float(v)) for v in achieved[k, :3, 3]]
        cells += [repr(float(v)) for v in qa[k]]
        cells.append(f"{pos_mm[k]:.6f}")
        cells.append("" if not np.isfinite(ang[k]) else f"{ang[k]:.6f}")
        cells.append(str(int(bool(res.converged[k]))))
        cells.append(str(int(not bool(prediction.unreachable[k]))))
        cells.append(str(res.status[k]))
        lines.append(",".join(cells))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def motion_measures(prediction: Any) -> dict[str, Any]:
    """What ``summary.md`` reports of the motion (module docstring)."""
    q = prediction.q
    time = prediction.time
    lower, upper, ranges = method_ranges(prediction)
    margin = np.deg2rad(AT_LIMIT_DEG)
    at_limit = (q <= lower + margin) | (q >= upper - margin)
    outside = (q < lower - 1e-9) | (q > upper + 1e-9)
    limits = speed_limits(prediction)
    if q.shape[0] > 1:
        speed = np.abs(np.diff(q, axis=0)) / np.diff(time)[:, None]
        peak = speed.max(axis=0)
        over = int(np.count_nonzero(np.any(speed > limits * (1 + 1e-6), axis=1)))
        change = np.abs(np.diff(q, axis=0))
        k, j = np.unravel_index(int(np.argmax(change)), change.shape)
        largest = (float(np.rad2deg(change[k, j])), JOINT_NAMES[j], int(k) + 1)
    else:
        peak = np.zeros(10)
        over = 0
        largest = (0.0, JOINT_NAMES[0], 0)
    return {
        "ranges": ranges,
        "at_limit": at_limit.sum(axis=0),
        "outside_frames": int(np.count_nonzero(outside.any(axis=1))),
        "peak_speed_deg_s": np.rad2deg(peak),
        "speed_limit_deg_s": np.rad2deg(limits),
        "frames_over_speed": over,
        "largest_change": largest,
    }


def summary_text(prediction: Any, source: str, command: str = "") -> str:
    """``summary.md`` (module docstring)."""
    s = prediction.model.subject
    res = prediction.result
    n = prediction.hand.n_frames
    reach_ok = ~prediction.unreachable
    conv = np.asarray(res.converged, bool)
    m = motion_measures(prediction)
    out = [f"# rhubm-qp prediction: {source}", ""]
    if command:
        out += [f"`{command}`", ""]
    side = "right" if prediction.side == "R" else "left (mirrored into the right-arm model)"
    out += [
        "## The person",
        "",
        f"- height {s.height:.3f} m, mass {s.mass:.1f} kg, {side} arm",
    ]
    names = {
        "torso_height": "torso height (lumbar base to shoulder)",
        "shoulder_offset": "shoulder offset (half the shoulder width)",
        "upper_arm": "upper arm",
        "forearm": "forearm",
        "hand": "hand (wrist to palm centre)",
    }
    for field, label in names.items():
        how = prediction.length_sources.get(field, "given" if field in s.measured else "?")
        out.append(f"- {label}: {getattr(s, field):.4f} m ({how})")
    pos = prediction.position_error * 1000
    ang = np.rad2deg(prediction.angle_error)
    out += [
        "",
        "## The prediction",
        "",
        f"- method `{prediction.method}`, prior: {prediction.prior_source}, task: "
        + (f"`{prediction.task}`" if prediction.task else "none given"),
        f"- hand path: {n} frames, {prediction.time[0]:g} to {prediction.time[-1]:g} s"
        + (", position-only (no hand orientation given)" if prediction.position_only else ""),
        f"- start posture: {prediction.start_source}",
        f"- converged frames: {int(conv.sum())} of {n} ({100 * conv.mean():.1f} %); of the "
        f"reachable frames {int((conv & reach_ok).sum())} of {int(reach_ok.sum())}",
        f"- frames out of reach: {int(prediction.unreachable.sum())}"
        + (
            f" (first: frame {prediction.reach.first}, "
            f"{prediction.reach.excess[prediction.reach.first] * 1000:.1f} mm beyond)"
            if prediction.reach.first is not None
            else ""
        ),
        f"- hand position error: median {np.median(pos):.3f} mm, largest {pos.max():.3f} mm"
        + (
            f"; orientation error: median {np.nanmedian(ang):.3f} deg, largest "
            f"{np.nanmax(ang):.3f} deg"
            if np.isfinite(ang).any()
            else ""
        ),
        f"- frames outside the {m['ranges']} joint limits: {m['outside_frames']}; frames over "
        f"the joint speed limits: {m['frames_over_speed']}",
        f"- largest per-frame change: {m['largest_change'][0]:.2f} deg "
        f"({m['largest_change'][1]}, frame {m['largest_change'][2]})",
        "",
        "| joint | frames at a limit | peak speed [deg/s] | speed limit [deg/s] |",
        "|---|---|---|---|",
    ]
    for j, name in enumerate(JOINT_NAMES):
        out.append(
            f"| {name} | {int(m['at_limit'][j])} | {m['peak_speed_deg_s'][j]:.1f} | "
            f"{m['speed_limit_deg_s'][j]:.0f} |"
        )
    out += ["", f"A joint is at a limit within {AT_LIMIT_DEG} deg of its {m['ranges']} bound."]
    notes = list(prediction.notes) + list(getattr(res, "messages", ()) or ())
    if notes:
        out += ["", "## What was estimated or flagged", ""] + [f"- {t}" for t in notes]
    return "\n".join(out) + "\n"


def write_prediction(
    prediction: Any, out: Path, *, figures: str = "summary", source: str = "", command: str = ""
) -> list[Path]:
    """Write the folder (module docstring) into ``out`` (an existing empty folder)."""
    from rhubm_qp.evaluate.report.opensim_files import write_model_mot, write_rajagopal_mot

    out = Path(out)
    written = [out / "angles.csv", out / "hand.csv", out / "model.osim", out / "model.xml"]
    write_angles_csv(out / "angles.csv", prediction.time, prediction.q)
    write_hand_table(out / "hand.csv", prediction)
    model = prediction.model
    (out / "model.osim").write_text(model.osim(), encoding="utf-8")
    (out / "model.xml").write_text(model.mjcf(), encoding="utf-8")
    write_model_mot(
        out / "prediction_rhubm.mot",
        prediction.time,
        prediction.q,
        model,
        "prediction",
        "model.osim",
    )
    write_rajagopal_mot(out / "prediction.mot", prediction.time, prediction.q, "prediction")
    written += [out / "prediction_rhubm.mot", out / "prediction.mot"]
    if figures in ("summary", "all"):
        from rhubm_qp.prediction.figures import angles_figure, hand_error_figure, render_prediction

        written.append(angles_figure(prediction, out / "angles.png"))
        written.append(render_prediction(prediction, out / "animation.mp4"))
        if figures == "all":
            written.append(hand_error_figure(prediction, out / "hand_error.png"))
    (out / "summary.md").write_text(summary_text(prediction, source, command), encoding="utf-8")
    written.append(out / "summary.md")
    return written


__all__ = ["AT_LIMIT_DEG", "FIGURE_CHOICES", "motion_measures", "summary_text", "write_prediction"]
