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
"""

from __future__ import annotations

import itertools
import math
import sys
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.exceptions import ScheduleError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = ["FramePhases", "Phase", "Schedule", "available_schedules", "load_schedule"]

SCHEDULE_DIR = Path(__file__).resolve().parent
_TOP_KEYS = {"name", "description", "payload", "source", "notes", "phases"}
_PHASE_KEYS = {"name", "description", "start", "end", "start_frame", "end_frame", "criterion"}
_FRACTION_TOL = 1e-9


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
    """

    name: str
    description: str
    payload: str | float | None
    phases: tuple[Phase, ...]
    units: Literal["fraction", "frame"] = "fraction"
    source: str = ""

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


def available_schedules() -> tuple[str, ...]:
    """Names of the schedules shipped with the package."""
    return tuple(sorted(p.stem for p in SCHEDULE_DIR.glob("*.toml")))


def load_schedule(name_or_path: str | Path | Schedule) -> Schedule:
    """Read a schedule by name (a shipped file) or from a TOML file path.

    Raises:
        ScheduleError: Unknown name, unreadable file, invalid TOML, or a missing/invalid key
            (the message names the file and the key).
    """
    if isinstance(name_or_path, Schedule):
        return name_or_path
    text = str(name_or_path)
    path = Path(text)
    if path.suffix == ".toml" and not path.exists() and path.parent == Path("."):
        shipped = SCHEDULE_DIR / path.name  # "drinking.toml" means the shipped file
        path = shipped if shipped.is_file() else path
    if not (path.suffix == ".toml" or path.exists() or "/" in text or "\\" in text):
        path = SCHEDULE_DIR / f"{text}.toml"
        if not path.is_file():
            raise ScheduleError(
                f"unknown schedule {text!r}; shipped: {', '.join(available_schedules())} "
                "(or give a path to a .toml file)"
            )
    try:
        with path.open("rb") as handle:
            data = tomllib.load(handle)
    except OSError as exc:
        raise ScheduleError(f"{path}: cannot read ({exc.strerror or exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScheduleError(f"{path}: not valid TOML ({exc})") from None
    return _parse(data, str(path))


def _parse(data: dict[str, Any], where: str) -> Schedule:
    def fail(key: str, message: str) -> ScheduleError:
        return ScheduleError(f"{where}: {key}: {message}")

    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise fail(unknown[0], f"unknown key; expected some of {sorted(_TOP_KEYS)}")
    for key in ("name", "phases"):
        if key not in data:
            raise fail(key, "missing")
    name = data["name"]
    if not isinstance(name, str) or not name.strip():
        raise fail("name", f"expected a non-empty string, got {name!r}")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise fail("description", f"expected a string, got {description!r}")
    payload = _payload(data.get("payload", "none"), fail)
    raw = data["phases"]
    if not isinstance(raw, list) or not raw or not all(isinstance(p, dict) for p in raw):
        raise fail("phases", "expected a non-empty array of tables ([[phases]])")
    phases = [_phase(p, i, fail) for i, p in enumerate(raw)]
    names = [p.name for p in phases]
    if len(set(names)) != len(names):
        raise fail("phases", f"duplicate phase names in {names}")
    by_fraction = [p.start is not None for p in phases]
    if all(by_fraction):
        units: Literal["fraction", "frame"] = "fraction"
        _check_contiguous([(p.start, p.end) for p in phases], 0.0, 1.0, fail)  # type: ignore[misc]
    elif not any(by_fraction):
        units = "frame"
        _check_frames(phases, fail)
    else:
        raise fail("phases", "give every phase either start/end fractions or start_frame/end_frame")
    return Schedule(name.strip(), description.strip(), payload, tuple(phases), units, where)


def _payload(value: Any, fail: Any) -> str | float | None:
    from rhubm_qp.criteria.context import PAYLOADS

    if isinstance(value, str):
        key = value.strip().lower()
        if key in ("none", ""):
            return None
        if key not in PAYLOADS:
            raise fail(
                "payload",
                f"unknown object {value!r}; expected a mass [kg], 'none' or "
                f"one of {sorted(PAYLOADS)}",
            )
        return key
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise fail("payload", f"expected an object name or a mass [kg], got {value!r}")
    if not (math.isfinite(value) and value >= 0.0):
        raise fail("payload", f"expected a finite mass >= 0 kg, got {value!r}")
    return float(value)


def _criterion_names() -> tuple[str, ...]:
    from rhubm_qp.criteria import CRITERIA

    return tuple(CRITERIA)


def _phase(raw: dict[str, Any], i: int, fail: Any) -> Phase:
    prefix = f"phases[{i}]"
    unknown = sorted(set(raw) - _PHASE_KEYS)
    if unknown:
        raise fail(f"{prefix}.{unknown[0]}", f"unknown key; expected some of {sorted(_PHASE_KEYS)}")
    for key in ("name", "criterion"):
        if key not in raw:
            raise fail(f"{prefix}.{key}", "missing")
    name = raw["name"]
    if not isinstance(name, str) or not name.strip():
        raise fail(f"{prefix}.name", f"expected a non-empty string, got {name!r}")
    criterion = raw["criterion"]
    valid = _criterion_names()
    if not isinstance(criterion, str) or (
        criterion.strip().upper() not in valid and criterion.strip().lower() != "none"
    ):
        raise fail(f"{prefix}.criterion", f"expected one of {[*valid, 'none']}, got {criterion!r}")
    crit = None if criterion.strip().lower() == "none" else criterion.strip().upper()
    description = raw.get("description", "")
    if not isinstance(description, str):
        raise fail(f"{prefix}.description", f"expected a string, got {description!r}")
    has_fraction = "start" in raw or "end" in raw
    has_frame = "start_frame" in raw or "end_frame" in raw
    if has_fraction == has_frame:
        raise fail(prefix, "give either start and end (fractions) or start_frame [and end_frame]")
    if has_fraction:
        bounds = []
        for key in ("start", "end"):
            value = raw.get(key)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise fail(f"{prefix}.{key}", f"expected a fraction 0..1, got {value!r}")
            if not 0.0 <= value <= 1.0:
                raise fail(f"{prefix}.{key}", f"expected a fraction 0..1, got {value!r}")
            bounds.append(float(value))
        if bounds[0] >= bounds[1]:
            raise fail(f"{prefix}.end", f"must exceed start ({bounds[0]}), got {bounds[1]}")
        return Phase(name.strip(), crit, bounds[0], bounds[1], description=description.strip())
    frames: list[int | None] = []
    for key in ("start_frame", "end_frame"):
        value = raw.get(key)
        if value is None and key == "end_frame":
            frames.append(None)
            continue
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise fail(f"{prefix}.{key}", f"expected a frame number >= 0, got {value!r}")
        frames.append(value)
    return Phase(
        name.strip(),
        crit,
        start_frame=frames[0],
        end_frame=frames[1],
        description=description.strip(),
    )


def _check_contiguous(bounds: list[tuple[float, float]], lo: float, hi: float, fail: Any) -> None:
    if abs(bounds[0][0] - lo) > _FRACTION_TOL:
        raise fail("phases[0].start", f"the first phase must start at {lo}, got {bounds[0][0]}")
    for i in range(1, len(bounds)):
        if abs(bounds[i][0] - bounds[i - 1][1]) > _FRACTION_TOL:
            raise fail(
                f"phases[{i}].start",
                f"must equal the previous phase's end ({bounds[i - 1][1]}), got {bounds[i][0]} "
                "(phases must not overlap or leave gaps)",
            )
    if abs(bounds[-1][1] - hi) > _FRACTION_TOL:
        raise fail(
            f"phases[{len(bounds) - 1}].end",
            f"the last phase must end at {hi}, got {bounds[-1][1]}",
        )


def _check_frames(phases: list[Phase], fail: Any) -> None:
    if phases[0].start_frame != 0:
        raise fail(
            "phases[0].start_frame", f"the first phase must start at 0, got {phases[0].start_frame}"
        )
    for i, phase in enumerate(phases):
        end = phase.end_frame
        if end is None and i < len(phases) - 1:
            raise fail(f"phases[{i}].end_frame", "missing (only the last phase may omit it)")
        if end is not None and end <= phase.start_frame:  # type: ignore[operator]
            raise fail(
                f"phases[{i}].end_frame",
                f"must exceed start_frame ({phase.start_frame}), got {end}",
            )
        if i and phase.start_frame != phases[i - 1].end_frame:
            raise fail(
                f"phases[{i}].start_frame",
                f"must equal the previous phase's end_frame "
                f"({phases[i - 1].end_frame}), got {phase.start_frame}",
            )
