"""Writing the chapter-4 analyses of measured postures (``rhubm-qp analyse nullspace`` and
``rhubm-qp analyse extrema``).

``analyse nullspace`` (one frame): ``nullspace.csv`` (one row per criterion, one column per
configuration, as Tables 4.1-4.4, plus rows of the signed path length from N [rad] and the hand
drift [mm, deg]), ``nullspace.md`` (the table, each row's maximum in bold and minimum in
italics, and whether N is a local extremum of each criterion), ``configurations.csv`` (the
joint angles of each configuration [deg]) and ``arm_configurations.png`` (stick figures, two
views).

``analyse extrema`` (many frames): ``extrema.csv`` (per frame and criterion: whether N is a
local maximum / minimum along its self-motion and its percentile) and ``extrema.md`` (pooled
fractions against the baseline of the other configurations of the same paths).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from rhubm_qp.evaluate.report.writers import _write_csv

if TYPE_CHECKING:
    from rhubm_qp.body.model import UpperBodyModel
    from rhubm_qp.evaluate.analysis.null_space import NullSpaceConfigurations
    from rhubm_qp.evaluate.analysis.self_motion_survey import CriterionExtrema, FramePath


def _local(values: np.ndarray, i: int) -> str:
    if i <= 0 or i >= values.size - 1:
        return "n/a (no neighbour on one side)"
    if values[i] > values[i - 1] and values[i] > values[i + 1]:
        return "local maximum"
    if values[i] < values[i - 1] and values[i] < values[i + 1]:
        return "local minimum"
    return "no"


def write_nullspace_report(
    configs: NullSpaceConfigurations,
    model: UpperBodyModel,
    out: Path,
    title: str,
    figures: bool = True,
) -> Path:
    """The files of the module docstring for one frame; returns ``nullspace.md``'s path."""
    out.mkdir(parents=True, exist_ok=True)
    labels = list(configs.labels)
    rows = [[name, *(f"{v:.6g}" for v in values)] for name, values in configs.criteria.items()]
    rows.append(["path_length_rad", *(f"{d:.4f}" for d in configs.distance)])
    rows.append(["hand_drift_mm", *(f"{1e3 * d:.2e}" for d in configs.position_drift)])
    rows.append(["hand_drift_deg", *(f"{np.rad2deg(d):.2e}" for d in configs.angle_drift)])
    _write_csv(out / "nullspace.csv", ["criterion", *labels], rows)
    _write_csv(
        out / "configurations.csv",
        ["configuration", *model.joint_names],
        (
            [label, *(f"{v:.4f}" for v in np.rad2deg(q))]
            for label, q in zip(labels, configs.q, strict=True)
        ),
    )
    n = configs.index("N")
    lines = [
        f"# {title}",
        "",
        "The measured posture N holds its hand pose; the arm swivels through the null space to "
        f"either side (signed joint-space path length from N [rad]: "
        f"{', '.join(f'{lab} {d:+.2f}' for lab, d in zip(labels, configs.distance, strict=True))}"
        "). Each row's maximum in bold, minimum in italics (as Tables 4.1-4.4).",
        "",
        configs.markdown(),
        "",
        "| criterion | N along its self-motion |",
        "|---|---|",
        *[f"| {name} | {_local(v, n)} |" for name, v in configs.criteria.items()],
        "",
        f"Largest hand drift: {1e3 * float(np.max(configs.position_drift)):.2e} mm, "
        f"{np.rad2deg(float(np.max(configs.angle_drift))):.2e} deg.",
    ]
    if configs.messages:
        lines += ["", *[f"- {m}" for m in configs.messages]]
    path = out / "nullspace.md"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    if figures:
        from rhubm_qp.evaluate.report.arm_figures import arm_figure

        arm_figure(model, configs.q, labels, out / "arm_configurations.png", title)
    return path


def _extrema_table(summary: Sequence[CriterionExtrema]) -> list[str]:
    header = [
        "criterion",
        "frames",
        "N local max",
        "baseline",
        "N local min",
        "baseline",
        "N path max",
        "N path min",
        "mean percentile",
    ]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for s in summary:
        top = 100 * float(np.mean(s.percentiles == 1.0)) if s.percentiles.size else np.nan
        bottom = 100 * float(np.mean(s.percentiles == 0.0)) if s.percentiles.size else np.nan
        lines.append(
            f"| {s.name} | {s.frames} | {100 * s.at_max:.1f} % | {100 * s.baseline_max:.1f} % | "
            f"{100 * s.at_min:.1f} % | {100 * s.baseline_min:.1f} % | {top:.1f} % | "
            f"{bottom:.1f} % | {s.mean_percentile:.2f} |"
        )
    return lines


def write_extrema_report(
    paths: Sequence[FramePath], out: Path, title: str, errors: Sequence[str] = ()
) -> Path:
    """The files of the module docstring for many frames; returns ``extrema.md``'s path."""
    from rhubm_qp.evaluate.analysis.self_motion_survey import summarise

    out.mkdir(parents=True, exist_ok=True)
    names = list(paths[0].values) if paths else []
    rows = []
    for p in paths:
        n = p.n_index
        for name in names:
            local = p.local(name, n)
            rows.append(
                [
                    p.participant,
                    p.task,
                    p.number,
                    p.frame,
                    name,
                    "true" if local == 1 else "false",
                    "true" if local == -1 else "false",
                    f"{p.percentile(name):.4f}",
                    p.distance.size,
                ]
            )
    header = ["participant", "task", "trial", "frame", "criterion", "local_max", "local_min"]
    _write_csv(out / "extrema.csv", [*header, "percentile", "configurations"], rows)
    tasks = list(dict.fromkeys(p.task for p in paths))
    lines = [
        f"# {title}",
        "",
        f"{len(paths)} measured frames of {len({(p.participant, p.task, p.number) for p in paths})}"
        f" trials ({', '.join(tasks)}). At each, the hand pose is held and the arm swivels "
        "through its null space; N is a local maximum (minimum) of a criterion when it is larger "
        "(smaller) there than at both neighbouring configurations. Baseline: the same test at "
        "the other interior configurations of the same paths. Percentile: N's rank among its "
        "path's configurations (0 lowest, 1 highest; 0.5 by chance); path max / min: N is the "
        "largest / smallest of its whole path (Tables 4.1-4.4's bold and italics).",
        "",
        "## All tasks",
        "",
        *_extrema_table(summarise(paths, names)),
    ]
    for task in tasks:
        mine = [p for p in paths if p.task == task]
        lines += ["", f"## {task}", "", *_extrema_table(summarise(mine, names))]
    if errors:
        lines += ["", "Not surveyed:", "", *[f"- {e}" for e in errors]]
    path = out / "extrema.md"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


__all__ = ["write_extrema_report", "write_nullspace_report"]
