"""The OpenSim side of a report: ``model_<participant>.osim`` and two ``.mot`` files per trial
and series (measured, each method).

- ``mot/<stem>_<label>.mot``: Rajagopal 2016 coordinates, the in-range equivalent where one
  exists (:func:`rhubm_qp.conventions.to_opensim_array`); its header lists the coordinates and
  times outside the Rajagopal ranges (:mod:`rhubm_qp.rajagopal`), which the stock model clamps
  or, for the locked wrist, does not show.
- ``mot/<stem>_<label>_rhubm.mot``: the model's own joint angles, which
  ``model_<participant>.osim`` (:mod:`rhubm_qp.osim`) plays back exactly; its header lists the
  frames outside that model's limits (shown as written: the coordinates are unclamped).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from rhubm_qp.conventions import OPENSIM_NAMES
from rhubm_qp.rajagopal import RAJAGOPAL_LOCKED, RAJAGOPAL_RANGES, RangeExcursion, range_excursions

if TYPE_CHECKING:
    from rhubm_qp.evaluate import Evaluation

RAJAGOPAL_NOTE = (
    "Rajagopal 2016 coordinates (rhubm-qp): for each posture the coordinate set inside the "
    "Rajagopal2016.osim ranges where one exists, else the equivalent closest to them."
)


def write_rajagopal_mot(
    path: str | Path, time: ArrayLike, q: ArrayLike, name: str
) -> list[RangeExcursion]:
    """Write ``q`` [rad] (N, 10) as Rajagopal coordinates; returns what stays outside."""
    from rhubm_qp.conventions import to_opensim_array
    from rhubm_qp.io import write_mot

    angles = to_opensim_array(q)
    excursions = range_excursions(
        time, angles, OPENSIM_NAMES, RAJAGOPAL_RANGES, locked=RAJAGOPAL_LOCKED
    )
    lines = [RAJAGOPAL_NOTE]
    if excursions:
        lines.append(
            "Outside the Rajagopal2016.osim ranges (OpenSim clamps these onto the bound, and "
            "shows a locked coordinate as 0):"
        )
        lines += ["  " + e.describe() for e in excursions]
    else:
        lines.append("Every frame lies inside the Rajagopal2016.osim ranges.")
    write_mot(path, time, angles, list(OPENSIM_NAMES), name=name, comments=lines)
    return excursions


def write_model_mot(
    path: str | Path, time: ArrayLike, q: ArrayLike, model: Any, name: str, osim_file: str
) -> list[RangeExcursion]:
    """Write ``q`` [rad] (N, 10) in the model's own coordinates (``model.joint_names``)."""
    from rhubm_qp.io import mot_header_text, write_mot

    names = list(model.joint_names)
    bounds = zip(names, model.lower, model.upper, strict=True)
    ranges = {n: (float(lo), float(hi)) for n, lo, hi in bounds}
    excursions = range_excursions(time, q, names, ranges)
    shown = mot_header_text(osim_file)
    lines = [f"rhubm-qp joint angles: play with {shown}, which shows them exactly."]
    if excursions:
        lines.append("Outside the model's limits (unclamped, so shown as written):")
        lines += ["  " + e.describe() for e in excursions]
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
    """``out/model_<participant>.osim`` per participant with a trial that ran."""
    models: dict[str, list[Any]] = {}
    for o in evaluation.outcomes:
        if o.ok and o.model is not None:
            models.setdefault(o.key.participant, []).append(o.model)
    paths = []
    for participant, tracked in models.items():
        path = out / f"model_{participant}.osim"
        path.write_text(_widest(tracked).osim(name=f"rhubm_{participant}"))
        paths.append(path)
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
    from rhubm_qp.report.names import outcome_stem
    from rhubm_qp.report.names import safe_label as _safe

    folder.mkdir(parents=True, exist_ok=True)
    stem = outcome_stem(o)
    osim_file = f"model_{o.key.participant}.osim"
    paths: list[Path] = []
    series: list[str] = []
    counts: list[tuple[str, str, int, int]] = []
    for label, q in [("measured", o.q_measured)] + [(m.label, m.q) for m in o.methods]:
        ok = np.all(np.isfinite(q), axis=1)
        if not ok.any():
            continue
        series.append(label)
        base = folder / f"{stem}_{_safe(label)}"
        path = base.with_name(base.name + ".mot")
        excursions = write_rajagopal_mot(path, o.time[ok], q[ok], f"{stem}_{label}")
        paths.append(path)
        outside = {e.coordinate: e.frames for e in excursions}
        counts += [(label, c, outside.get(c, 0), int(ok.sum())) for c in OPENSIM_NAMES]
        if o.model is not None:
            own = base.with_name(base.name + "_rhubm.mot")
            write_model_mot(own, o.time[ok], q[ok], o.model, f"{stem}_{label}", osim_file)
            paths.append(own)
    return TrialMot(tuple(paths), tuple(series), tuple(counts))


def _widest(models: Sequence[Any]) -> Any:
    """The participant's model, with the widest of its trials' limits (``--limits subject``
    gives each trial its own; the coordinates are unclamped, so every trial plays exactly)."""
    first = models[0]
    lower = np.min([m.lower for m in models], axis=0)
    upper = np.max([m.upper for m in models], axis=0)
    if np.array_equal(lower, first.lower) and np.array_equal(upper, first.upper):
        return first
    return type(first)(first.subject, limits=(lower, upper))


def summary_section(files: OpenSimFiles, animations: Sequence[Path], out: Path) -> list[str]:
    """Markdown lines: what to open and how, and the frames outside the Rajagopal ranges (none
    when the report has no such file: ``--figures none``)."""
    if not (files.models or files.mot or animations):
        return []
    lines = ["## Files to open", ""]
    if files.models:
        names = ", ".join(f"`{p.name}`" for p in files.models)
        lines += [
            f"- OpenSim models of the chain: {names}. In the OpenSim GUI: File > Open Model, then "
            "File > Load Motion with a `mot/*_rhubm.mot` of the same participant: the model's "
            "own joint angles, shown exactly. From Python: `opensim.Model(path)`.",
        ]
    if files.mot:
        lines.append(
            "- `mot/<participant>_<task>_<n>_<series>.mot`: the same motions as Rajagopal 2016 "
            "coordinates, for `Rajagopal2016.osim` (opensim-models); see *Rajagopal ranges* "
            "below for what that model cannot show."
        )
    if animations:
        listed = ", ".join(
            f"[{p.name}]({p.relative_to(out).as_posix() if p.is_relative_to(out) else p})"
            for p in animations
        )
        lines.append(
            f"- Animations (measured arm black, each method in colour; front and side views): "
            f"{listed}. Open them in a browser or any video player."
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
            "they exist), summed over trials. OpenSim moves such values onto the bound; the "
            "wrist is locked at 0 in that model, which shows no wrist motion at all. The "
            "chain's own model (`model_*.osim`) shows every frame as it is. Geometry differs "
            "too: see the README, *Which OpenSim model*.",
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
    return lines
