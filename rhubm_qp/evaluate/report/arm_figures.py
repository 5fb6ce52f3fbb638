"""Stick figures of arm configurations (matplotlib, imported here only, with the Agg backend).

:func:`arm_figure` draws each posture as torso (lumbar base to the top of the trunk), shoulder
girdle (trunk top to the shoulder centre), upper arm, forearm and hand (wrist to palm centre),
in the model's base frame (ISB: x forward, y up, z right) projected on two planes: the frontal
plane seen from behind (horizontal: z, the person's right) and the sagittal plane seen from the
right (horizontal: x, forward).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from rhubm_qp.evaluate.report.figures import _pyplot

if TYPE_CHECKING:
    from rhubm_qp.body.model import UpperBodyModel


def stick_points(model: UpperBodyModel, q: Any) -> np.ndarray:
    """Points (K, 6, 3) [m] of each posture: base, trunk top, shoulder, elbow, wrist, palm.

    The trunk top is the point above the base at the shoulder's height at q = 0, turned with
    the torso joints (the model's trunk has no other landmark).
    """
    arr = np.atleast_2d(np.asarray(q, float))
    marks = model.landmarks(arr)
    torso = model.segment_rotations(arr)["torso"]
    height = float(model.landmarks(np.zeros(arr.shape[1]))["shoulder"][1])
    top = torso @ np.array([0.0, height, 0.0])
    base = np.zeros_like(top)
    return np.stack(
        [base, top, marks["shoulder"], marks["elbow"], marks["wrist"], marks["hand"]], axis=1
    )


def arm_figure(
    model: UpperBodyModel,
    q: Any,
    labels: Sequence[str],
    path: Path,
    title: str = "",
    highlight: str = "N",
) -> Path:
    """Each posture of ``q`` (K, 10) as a stick figure, front and side views."""
    plt = _pyplot()
    points = stick_points(model, q)
    cmap = plt.get_cmap("viridis")
    fig, axes = plt.subplots(1, 2, figsize=(10, 5.5), constrained_layout=True)
    views = (
        ("frontal plane (seen from behind)", 2, 1),
        ("sagittal plane (seen from the right)", 0, 1),
    )
    for ax, (name, h, v) in zip(axes, views, strict=True):
        for k, label in enumerate(labels):
            p = points[k]
            bold = label == highlight
            color = "black" if bold else cmap(k / max(len(labels) - 1, 1))
            ax.plot(p[:3, h], p[:3, v], color="0.6", lw=3 if bold else 1.5, zorder=1)
            ax.plot(
                p[2:, h],
                p[2:, v],
                "-o",
                color=color,
                lw=3.0 if bold else 1.6,
                ms=4 if bold else 3,
                label=label,
                zorder=3 if bold else 2,
            )
            ax.annotate(
                label,
                p[3, [h, v]],
                textcoords="offset points",
                xytext=(4, 4),
                fontsize=8,
                color=color,
            )
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(name, fontsize=9)
        ax.set_xlabel(("x forward" if h == 0 else "z right") + " [m]")
        ax.set_ylabel("y up [m]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="lower left", fontsize=8, ncols=2)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


__all__ = ["arm_figure", "stick_points"]
