"""The OpenSim side of a report: ``model_<participant>.osim`` and ``model_<participant>.xml``
(MJCF) and two ``.mot`` files per trial and series (measured, each method).

- ``model_<participant>.osim`` / ``.xml``: the chain the methods ran on. Its coordinate ranges
  are the **widest** of the limits the report's methods held (Table 3.8 of Trivedi's
  dissertation, or it widened to the person's trials with ``--limits subject``, and
  ``qp_human``'s anatomical ranges), so that no method's motion lies outside the file's
  ranges because of another method's limits; the coordinates are unclamped, so every frame
  plays as written anyway. The Table 3.8 wrist flexion of 154.8 deg (a typo of the
  dissertation's, its own range-of-motion column implies 124.8) is carried as printed: it is
  the limit the dissertation's methods ran with (:mod:`rhubm_qp.body.joint_ranges`).
- ``mot/<stem>_<label>.mot``: Rajagopal 2016 coordinates, the in-range equivalent where one
  exists (:func:`rhubm_qp.body.conventions.to_opensim_array`); its header lists the coordinates and
  times outside the Rajagopal ranges (:mod:`rhubm_qp.body.rajagopal`), which the stock model clamps
  or, for the locked wrist, does not show. A **left arm** is written un-mirrored with the
  model's left-arm coordinates (``arm_flex_l`` ... ``wrist_dev_l``, whose axes mirror the right
  arm's, so the values are those of the mirrored arm) and ``lumbar_bending`` and
  ``lumbar_rotation`` negated (the torso is not mirrored in Rajagopal2016.osim), so it plays on
  that model's left arm.
- ``mot/<stem>_<label>_rhubm.mot``: the model's own joint angles, which
  ``model_<participant>.osim`` (:mod:`rhubm_qp.body.osim`) plays back exactly (a left arm mirrored
  onto the chain's right arm, as it was tracked); its header names the limits of the series
  (the method's own) and lists the frames outside them (shown as written: the coordinates are
  unclamped).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from rhubm_qp.body.conventions import OPENSIM_NAMES
from rhubm_qp.body.rajagopal import (
    RAJAGOPAL_LOCKED,
    RAJAGOPAL_RANGES,
    RangeExcursion,
    range_excursions,
)

if TYPE_CHECKING:
    from rhubm_qp.evaluate import Evaluation

RAJAGOPAL_NOTE = (
    "Rajagopal 2016 coordinates (rhubm-qp): for each posture the coordinate set inside the "
    "Rajagopal2016.osim ranges where one exists, else the equivalent closest to them."
)
LEFT_NOTE = (
    "Left arm: the model's left-arm coordinates (_l), un-mirrored (lumbar_bending and "
    "lumbar_rotation negated), so it plays on the left arm of Rajagopal2016.osim."
)
#: The Rajagopal coordinates of a left arm, in :data:`OPENSIM_NAMES` order.
OPENSIM_NAMES_LEFT: tuple[str, ...] = tuple(
    n[:-2] + "_l" if n.endswith("_r") else n for n in OPENSIM_NAMES
)
#: The torso coordinates whose sign a mirror through the sagittal plane changes (rotations
#: about the base frame's x and y axes; ``lumbar_extension`` turns about z and keeps its sign).
MIRRORED_TORSO = ("lumbar_bending", "lumbar_rotation")


def rajagopal_angles(q: ArrayLike, side: str = "R") -> tuple[Any, tuple[str, ...]]:
    """The Rajagopal coordinates [rad] (N, 10) of postures ``q`` [rad] tracked as a right arm,
    and their names: for ``side="L"`` (a left arm measured mirrored) the left arm's coordinates,
    un-mirrored (module docstring)."""
    from rhubm_qp.body.conventions import to_opensim_array

    angles = to_opensim_array(q)
    if side != "L":
        return angles, OPENSIM_NAMES
    for name in MIRRORED_TORSO:
        angles[:, OPENSIM_NAMES.index(name)] *= -1.0
    return angles, OPENSIM_NAMES_LEFT


def write_rajagopal_mot(
    path: str | Path, time: ArrayLike, q: ArrayLike, name: str, side: str = "R"
) -> list[RangeExcursion]:
    """Write ``q`` [rad] (N, 10) as Rajagopal coordinates (a left arm on the model's left arm:
    :func:`rajagopal_angles`); returns what stays outside, named by the right-arm coordinates
    (the left arm's ranges are the same)."""
    from rhubm_qp.datasets.io import write_mot

    angles, names = rajagopal_angles(q, side)
    # the ranges are symmetric where the sign changed (lumbar: -90..90), so counts are side-free
    excursions = range_excursions(
        time, angles, OPENSIM_NAMES, RAJAGOPAL_RANGES, locked=RAJAGOPAL_LOCKED
    )
    lines = [RAJAGOPAL_NOTE] + ([LEFT_NOTE] if side == "L" else [])
    if excursions:
        lines.append(
            "Outside the Rajagopal2016.osim ranges (OpenSim clamps these onto the bound, and "
            "shows a locked coordinate as 0):"
        )
        side_names = dict(zip(OPENSIM_NAMES, names, strict=True))
        lines += ["  " + _renamed(e.describe(), e.coordinate, side_names) for e in excursions]
    else:
        lines.append("Every frame lies inside the Rajagopal2016.osim ranges.")
    write_mot(path, time, angles, list(names), name=name, comments=lines)
    return excursions


def _renamed(text: str, coordinate: str, names: dict[str, str]) -> str:
    """``text`` of a right-arm coordinate's excursion under the coordinate's written name."""
    return names[coordinate] + text[len(coordinate) :] if text.startswith(coordinate) else text


def write_model_mot(
    path: str | Path,
    time: ArrayLike,
    q: ArrayLike,
    model: Any,
    name: str,
    osim_file: str,
    limits: Any = None,
    limits_name: str = "",
    side: str = "R",
) -> list[RangeExcursion]:
    """Write ``q`` [rad] (N, 10) in the model's own coordinates (``model.joint_names``); the
    header counts the frames outside ``limits`` (a :class:`~rhubm_qp.body.joint_ranges.JointRanges`,
    the series' own; None: the model's), named ``limits_name``."""
    from rhubm_qp.datasets.io import mot_header_text, write_mot

    names = list(model.joint_names)
    lower, upper = (model.lower, model.upper) if limits is None else (limits.lower, limits.upper)
    bounds = zip(names, lower, upper, strict=True)
    ranges = {n: (float(lo), float(hi)) for n, lo, hi in bounds}
    excursions = range_excursions(time, q, names, ranges)
    shown = mot_header_text(osim_file)
    lines = [f"rhubm-qp joint angles: play with {shown}, which shows them exactly."]
    if side == "L":
        lines.append("Left arm, mirrored onto the chain's right arm as it was tracked.")
    which = f"{limits_name} limits" if limits_name else "the model's limits"
    if excursions:
        lines.append(f"Outside its joint limits ({which}; unclamped, so shown as written):")
        lines += ["  " + e.describe() for e in excursions]
    else:
        lines.append(f"Every frame lies inside its joint limits ({which}).")
    write_mot(path, time, q, names, name=name, comments=lines)
    return excursions


@dataclass
class OpenSimFiles:
    """What :func:`write_opensim_files` wrote, and the Rajagopal excursions per series."""

    models: list[Path] = field(default_factory=list)
    mot: list[Path] = field(default_factory=list)
    #: (series label, coordinate) -> [frames outside, frames written], summed over trials
    rajagopal: dict[tuple[str, str], list[int]] = field(default_factory=dict)
    series: list[str] = field(default_factory=list)

    def add(self, trial: TrialMot) -> None:
        """Count one trial's files in (trials added in the report's order)."""
        self.mot += trial.paths
        self.series += [label for label in trial.series if label not in self.series]
        for label, coordinate, outside, written in trial.counts:
            cell = self.rajagopal.setdefault((label, coordinate), [0, 0])
            cell[0] += outside
            cell[1] += written


def write_opensim_files(
    evaluation: Evaluation, out: Path, mot_folder: Path | None = None
) -> OpenSimFiles:
    """``out/model_<participant>.osim`` per participant and, with a ``mot_folder``, both
    ``.mot`` files per trial and series there."""
    files = OpenSimFiles(models=write_models(evaluation, out))
    if mot_folder is None:
        return files
    for o in evaluation.outcomes:
        if o.ok:
            files.add(write_trial_mot(o, mot_folder))
    return files


def write_models(evaluation: Evaluation, out: Path) -> list[Path]:
    """``out/model_<participant>.osim`` and ``out/model_<participant>.xml`` (MJCF) per
    participant with a trial that ran, with the widest of the limits its trials' methods held
    (module docstring), and ``out/model.xml``: the MJCF of the first participant (in sorted
    order; the only one in a report of one person), the file a MuJoCo user opens first."""
    models: dict[str, list[Any]] = {}
    held: dict[str, list[Any]] = {}
    for o in evaluation.outcomes:
        if o.ok and o.model is not None:
            models.setdefault(o.key.participant, []).append(o.model)
            held.setdefault(o.key.participant, []).extend(
                m.limit_ranges for m in o.methods if m.limit_ranges is not None
            )
    paths = []
    first = None
    for participant in sorted(models):
        model = _widest(models[participant], held[participant])
        path = out / f"model_{participant}.osim"
        path.write_text(model.osim(name=f"rhubm_{participant}"))
        mjcf = out / f"model_{participant}.xml"
        text = model.mjcf(name=f"rhubm_{participant}")
        mjcf.write_text(text)
        paths += [path, mjcf]
        first = text if first is None else first
    if first is not None:  # the name a viewer opens without choosing: the first participant's
        (out / "model.xml").write_text(first)
        paths.append(out / "model.xml")
    return paths


@dataclass(frozen=True)
class TrialMot:
    """The ``.mot`` files of one trial and its Rajagopal excursions.

    Attributes:
        paths: The files written, in order.
        series: The series written (``measured``, then each method's label).
        counts: Per series and coordinate: (frames outside, frames written).
    """

    paths: tuple[Path, ...]
    series: tuple[str, ...]
    counts: tuple[tuple[str, str, int, int], ...]


def write_trial_mot(o: Any, folder: Path) -> TrialMot:
    """Both ``.mot`` files of each series (measured, each method) of one trial in ``folder``;
    a series without a finite frame is skipped."""
    from rhubm_qp.evaluate.report.names import outcome_stem
    from rhubm_qp.evaluate.report.names import safe_label as _safe

    folder.mkdir(parents=True, exist_ok=True)
    stem = outcome_stem(o)
    osim_file = f"model_{o.key.participant}.osim"
    paths: list[Path] = []
    series: list[str] = []
    counts: list[tuple[str, str, int, int]] = []
    side = o.key.side
    measured = [("measured", o.q_measured, None, "")]
    own_limits = [(m.label, m.q, m.limit_ranges, m.limits) for m in o.methods]
    for label, q, limits, limits_name in measured + own_limits:
        ok = np.all(np.isfinite(q), axis=1)
        if not ok.any():
            continue
        series.append(label)
        base = folder / f"{stem}_{_safe(label)}"
        path = base.with_name(base.name + ".mot")
        excursions = write_rajagopal_mot(path, o.time[ok], q[ok], f"{stem}_{label}", side)
        paths.append(path)
        outside = {e.coordinate: e.frames for e in excursions}
        counts += [(label, c, outside.get(c, 0), int(ok.sum())) for c in OPENSIM_NAMES]
        if o.model is not None:
            own = base.with_name(base.name + "_rhubm.mot")
            write_model_mot(
                own,
                o.time[ok],
                q[ok],
                o.model,
                f"{stem}_{label}",
                osim_file,
                limits=limits,
                limits_name=limits_name,
                side=side,
            )
            paths.append(own)
    return TrialMot(tuple(paths), tuple(series), tuple(counts))


def _widest(models: Sequence[Any], limits: Sequence[Any] = ()) -> Any:
    """The participant's model, with the widest of its trials' limits (``--limits subject``
    gives each trial its own) and of the methods' own ``limits`` (``qp_human``'s anatomical
    ranges); the coordinates are unclamped, so every trial plays exactly."""
    first = models[0]
    lower = np.min([m.lower for m in models] + [r.lower for r in limits], axis=0)
    upper = np.max([m.upper for m in models] + [r.upper for r in limits], axis=0)
    if np.array_equal(lower, first.lower) and np.array_equal(upper, first.upper):
        return first
    return type(first)(first.subject, limits=(lower, upper))


def summary_section(
    files: OpenSimFiles, animations: Sequence[Path], out: Path, evaluation: Any = None
) -> list[str]:
    """Markdown lines: what to open and how, the frames outside the Rajagopal ranges and the
    hand and forearm errors its clamping causes (none when the report has no such file:
    ``--figures none``)."""
    if not (files.models or files.mot or animations):
        return []
    lines = ["## Files to open", ""]
    osim = [p for p in files.models if p.suffix == ".osim"]
    if osim:
        names = ", ".join(f"`{p.name}`" for p in osim)
        lines += [
            f"- OpenSim models of the chain: {names} (the same chain for MuJoCo: "
            "`model_<participant>.xml`). In the OpenSim GUI: File > Open Model, then "
            "File > Load Motion with a `mot/*_rhubm.mot` of the same participant: the model's "
            "own joint angles, shown exactly (a left arm mirrored onto the chain's right arm, "
            "as it was tracked). From Python: `opensim.Model(path)`. Its coordinate ranges are "
            "the widest of the limits this report's methods held (see *Joint limits* above), "
            "so that no method is shown outside a range that is not its own; the coordinates "
            "are unclamped, so every frame plays as written. Each `_rhubm.mot` header counts "
            "the frames outside its own method's limits.",
        ]
    if files.mot:
        lines.append(
            "- `mot/<participant>_<task>_<n>_<side>_<series>.mot`: the same motions as "
            "Rajagopal 2016 coordinates, for `Rajagopal2016.osim` (opensim-models); a left arm "
            "(`_L_`) uses that model's left-arm coordinates (`arm_flex_l` ... `wrist_dev_l`), "
            "un-mirrored, so it plays on its left arm. See *Rajagopal ranges* below for what "
            "that model cannot show."
        )
    if animations:
        listed = ", ".join(
            f"[{p.name}]({p.relative_to(out).as_posix() if p.is_relative_to(out) else p.name})"
            for p in animations
        )
        lines.append(
            "- Animations (the measured arm thick and grey, each method in its colour; front "
            "and side views; a left arm drawn as a left arm, its title says so; lengths in "
            f"metres, errors in degrees): {listed}. Open them in a browser or any video player."
        )
    else:
        lines.append(
            "- No animations in this report (each costs about as much as tracking 10 trials): "
            "`--animations first` draws one per task, `--figures all` one per trial, "
            "`rhubm-qp animate DATA --participant P --task T` any one trial."
        )
    lines.append("")
    if files.rajagopal:
        lines += [
            "### Rajagopal ranges",
            "",
            "Frames outside the ranges of `Rajagopal2016.osim` in the written `.mot` files "
            "(after choosing, per posture, the equivalent coordinates inside the ranges where "
            "they exist), summed over trials (a left arm's `_l` coordinate counted in its "
            "`_r` row: the ranges are the same). OpenSim moves such values onto the bound "
            "without a warning (AnalyzeTool prints none); the wrist is locked at 0 in that "
            "model, which shows no wrist motion at all.",
            "",
            "| coordinate | range [deg] | " + " | ".join(files.series) + " |",
            "|---|---|" + "---|" * len(files.series),
        ]
        for coordinate in OPENSIM_NAMES:
            lo, hi = np.rad2deg(RAJAGOPAL_RANGES[coordinate])
            note = " (locked)" if coordinate in RAJAGOPAL_LOCKED else ""
            cells = []
            for label in files.series:
                bad, total = files.rajagopal.get((label, coordinate), [0, 0])
                cells.append(f"{bad}/{total}" + (", all shown as 0" if note else ""))
            lines.append(f"| {coordinate}{note} | {lo:.0f}..{hi:.0f} | " + " | ".join(cells) + " |")
        lines.append("")
        if evaluation is not None:
            lines += clamping_table(evaluation)
    return lines


def clamping_table(evaluation: Any) -> list[str]:
    """Per trial and series: median / max [deg] of the hand-orientation and forearm-direction
    errors that Rajagopal2016.osim's clamping and locked wrist cause (the method's numbers are
    ``measures.csv``'s ``rajagopal_*`` columns)."""
    from rhubm_qp.evaluate.measures import median_and_max, rajagopal_clamp_errors

    ran = [o for o in evaluation.outcomes if o.ok and o.model is not None]
    if not ran:
        return []
    labels = [spec.label for spec in evaluation.methods]
    lines = [
        "**What the clamping does to the hand.** Per trial and series: the angle [deg] between "
        "the hand's orientation as written and as `Rajagopal2016.osim` shows it (clamped onto "
        "its ranges, wrist locked at 0), then the same for the forearm's direction (elbow to "
        "wrist), as median / max over the frames; computed with the Rajagopal coordinate "
        "definitions on the trial's chain (`rhubm_qp.evaluate.measures.rajagopal_clamp_errors`), "
        "so it is the error of the clamping and the locked wrist alone: the two models' "
        "different elbow and pronation axes add up to about 14 deg (forearm) and 27 deg (hand) "
        "on top (README, *Which OpenSim model*). The methods' numbers are the `rajagopal_*` "
        "columns of `measures.csv`.",
        "",
        "| trial | " + " | ".join(["measured", *labels]) + " |",
        "|---|" + "---|" * (1 + len(labels)),
    ]
    worst = 0.0
    for o in ran:
        hand, fore = rajagopal_clamp_errors(o.model, o.q_measured)
        cells = [_clamp_cell(median_and_max(hand), median_and_max(fore))]
        worst = max(worst, float(np.nan_to_num(np.nanmax(hand), nan=0.0)) if hand.size else 0.0)
        for lab in labels:
            m = o.method(lab)
            cells.append(_clamp_cell(m.rajagopal_hand_deg, m.rajagopal_forearm_deg))
            worst = max(worst, float(np.nan_to_num(m.rajagopal_hand_deg[1], nan=0.0)))
        lines.append(f"| {o.key} | " + " | ".join(cells) + " |")
    lines += [
        "",
        f"Use `model_<participant>.osim` with the `_rhubm.mot` files whenever the hand or "
        f"forearm matters (here the clamping alone turns the hand by up to {worst:.0f} deg): "
        "it shows every frame exactly. Use `Rajagopal2016.osim` only for what its coordinates "
        "can hold (the torso, the shoulder within +-90 deg, the elbow), or unlock its wrist "
        "and widen `pro_sup` first.",
        "",
    ]
    return lines


def _clamp_cell(hand: Sequence[float], forearm: Sequence[float]) -> str:
    """``hand median / max; forearm median / max`` [deg]."""
    if not np.isfinite(hand[0]):
        return "n/a"
    return f"hand {hand[0]:.1f} / {hand[1]:.1f}; forearm {forearm[0]:.1f} / {forearm[1]:.1f}"
