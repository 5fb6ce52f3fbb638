"""Reading phase schedules from TOML files (the format is in :mod:`rhubm_qp.ik.phases`).

Every key is checked once here, at the file boundary; the messages name the file and the key.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any, Literal

from rhubm_qp.exceptions import ScheduleError
from rhubm_qp.ik.phases.schedule import Phase, Schedule

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = ["SCHEDULE_DIR", "available_schedules", "load_schedule"]

#: The folder of the shipped schedules (package data ``rhubm_qp/ik/phases/*.toml``).
SCHEDULE_DIR = Path(__file__).resolve().parent
_TOP_KEYS = {
    "name",
    "description",
    "payload",
    "source",
    "notes",
    "phases",
    "segmentation",
    "analysis",
}
_PHASE_KEYS = {"name", "description", "start", "end", "start_frame", "end_frame", "criterion"}
_FRACTION_TOL = 1e-9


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
    segmentation = _segmentation(data.get("segmentation"), names, fail)
    analysis = data.get("analysis", {})
    if not isinstance(analysis, dict):
        raise fail("analysis", f"expected a table ([analysis]), got {analysis!r}")
    return Schedule(
        name.strip(),
        description.strip(),
        payload,
        tuple(phases),
        units,
        where,
        segmentation,
        analysis,
    )


def _segmentation(value: Any, names: list[str], fail: Any) -> str | None:
    """The segmentation rule's name, checked to exist and to find these phases."""
    if value is None:
        return None
    from rhubm_qp.ik.phases.rules import RULES

    if not isinstance(value, str) or value not in RULES:
        raise fail("segmentation", f"expected one of {sorted(RULES)}, got {value!r}")
    found = list(RULES[value].phase_names)
    if names != found:
        raise fail(
            "phases",
            f"the segmentation rule {value!r} finds the phases {found}; the file names {names}",
        )
    return value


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
