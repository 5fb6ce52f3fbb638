"""The phase schedule of a task and its phases (see :mod:`rhubm_qp.ik.phases` for the file
format)."""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.exceptions import ScheduleError

__all__ = ["FramePhases", "Phase", "Schedule"]


@dataclass(frozen=True)
class Phase:
    """One phase: its name, dominant criterion (None: no gradient weights) and bounds.

    Attributes:
        name: Phase name (``"P1"``).
        criterion: Criterion name (``"LM"``, ...) or None.
        start: Start as a fraction of the trial (fraction schedules), else None.
        end: End as a fraction of the trial, else None.
        start_frame: First frame (frame schedules), else None.
        end_frame: One past the last frame, or None (to the end / fraction schedules).
        description: What happens in the phase.
    """

    name: str
    criterion: str | None
    start: float | None = None
    end: float | None = None
    start_frame: int | None = None
    end_frame: int | None = None
    description: str = ""


@dataclass(frozen=True)
class FramePhases:
    """Per-frame phase of a trial of N frames.

    Attributes:
        names: Phase name per frame, (N,).
        criteria: Dominant criterion name (or None) per frame, (N,).
        index: Phase index per frame, (N,) int.
        bounds: ``(start, end)`` frame range of each phase (end exclusive; may be empty).
    """

    names: tuple[str, ...]
    criteria: tuple[str | None, ...]
    index: NDArray[np.int64]
    bounds: tuple[tuple[int, int], ...]


@dataclass(frozen=True)
class Schedule:
    """A task's phase schedule (see the module docstring for the file format).

    Attributes:
        name: Task name.
        description: What the task is and where its schedule comes from.
        payload: A Table 3.3 object name, a mass [kg], or None.
        phases: The phases in order.
        units: ``"fraction"`` or ``"frame"``.
        source: The file it was read from (empty if built in code).
        segmentation: The rule (:data:`rhubm_qp.ik.phases.rules.RULES`) that finds the phases
            of each trial from its motion, or None: the phases are the fractions (or frames)
            given. With a rule the fractions are the fallback for a trial the rule cannot read.
        analysis: How the schedule was made (e.g. the chapter-5 settings and the participants
            of ``rhubm-qp analyse dominance``); metadata, not used to track.
    """

    name: str
    description: str
    payload: str | float | None
    phases: tuple[Phase, ...]
    units: Literal["fraction", "frame"] = "fraction"
    source: str = ""
    segmentation: str | None = None
    analysis: Mapping[str, object] = field(default_factory=dict, compare=False)

    @property
    def payload_kg(self) -> float:
        """The payload's mass [kg] (Table 3.3 for object names; 0 for none)."""
        if self.payload is None:
            return 0.0
        if isinstance(self.payload, str):
            from rhubm_qp.criteria.context import PAYLOADS

            return float(PAYLOADS[self.payload])
        return float(self.payload)

    @property
    def criteria(self) -> tuple[str | None, ...]:
        """Dominant criterion of each phase."""
        return tuple(p.criterion for p in self.phases)

    def phase_at(self, n_frames: int) -> FramePhases:
        """The phase of every frame of a trial of ``n_frames`` frames.

        Fractions map to frames as ``floor(fraction * n_frames + 0.5)`` (frame i spans
        ``[i, i + 1) / n_frames`` of the trial), so every frame is in exactly one phase.

        Raises:
            ScheduleError: ``n_frames < 1``, or a frame schedule that does not fit the trial.
        """
        n = int(n_frames)
        if n < 1:
            raise ScheduleError(f"schedule {self.name!r}: n_frames must be >= 1, got {n_frames!r}")
        if self.units == "fraction":
            starts = [math.floor(float(p.start) * n + 0.5) for p in self.phases]  # type: ignore[arg-type]
        else:
            starts = [int(p.start_frame) for p in self.phases]  # type: ignore[arg-type]
            last_end = self.phases[-1].end_frame
            if starts[-1] >= n or (last_end is not None and last_end != n):
                raise ScheduleError(
                    f"schedule {self.name!r} ({self.source or 'in code'}): its frames "
                    f"(last phase {starts[-1]}..{last_end if last_end is not None else 'end'}) "
                    f"do not fit a trial of {n} frames"
                )
        edges = [*starts, n]
        index = np.empty(n, dtype=np.int64)
        bounds = []
        for i in range(len(self.phases)):
            index[edges[i] : edges[i + 1]] = i
            bounds.append((edges[i], edges[i + 1]))
        names = tuple(self.phases[i].name for i in index)
        criteria = tuple(self.phases[i].criterion for i in index)
        return FramePhases(names, criteria, index, tuple(bounds))

    def with_frames(self, starts: Any) -> Schedule:
        """The same phases with a trial's own phase markers: first frame of each phase.

        Raises:
            ScheduleError: Not one strictly increasing start per phase beginning at 0.
        """
        marks = [int(s) for s in starts]
        if (
            len(marks) != len(self.phases)
            or marks[0] != 0
            or any(b <= a for a, b in itertools.pairwise(marks))
        ):
            raise ScheduleError(
                f"schedule {self.name!r}: expected {len(self.phases)} strictly increasing phase "
                f"start frames beginning at 0, got {marks}"
            )
        ends: list[int | None] = [*marks[1:], None]
        phases = tuple(
            replace(p, start=None, end=None, start_frame=s, end_frame=e)
            for p, s, e in zip(self.phases, marks, ends, strict=True)
        )
        return replace(self, phases=phases, units="frame")
