"""Writing phase schedules as TOML files that :func:`~rhubm_qp.ik.phases.load_schedule` reads back.

The format is the one of :mod:`rhubm_qp.ik.phases`; ``segmentation`` and the ``[analysis]`` table
are written when the schedule has them. Values are written so that reading the file gives the
same schedule (floats with ``repr``, strings with JSON escapes, which TOML's basic strings
share).
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from rhubm_qp.exceptions import ScheduleError
from rhubm_qp.ik.phases.schedule import Schedule

__all__ = ["schedule_toml", "write_schedule"]


def _value(value: Any, where: str) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        text = repr(value)
        return text if any(c in text for c in ".en") else text + ".0"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, Sequence):
        return "[" + ", ".join(_value(v, where) for v in value) + "]"
    try:  # numpy scalars
        return _value(value.item(), where)
    except AttributeError:
        raise ScheduleError(
            f"{where}: cannot write a {type(value).__name__} to TOML ({value!r})"
        ) from None


def _table(name: str, table: Mapping[str, Any]) -> list[str]:
    lines = [f"[{name}]"]
    nested = []
    for key, value in table.items():
        if isinstance(value, Mapping):
            nested.append((key, value))
        else:
            lines.append(f"{_key(key)} = {_value(value, f'{name}.{key}')}")
    for key, value in nested:
        lines += ["", *_table(f"{name}.{_key(key)}", value)]
    return lines


def _key(key: str) -> str:
    bare = key.replace("_", "").replace("-", "").isalnum() and key.isascii()
    return key if bare else json.dumps(key)


def schedule_toml(schedule: Schedule, comments: Iterable[str] = ()) -> str:
    """The TOML text of ``schedule``, with ``comments`` as ``#`` lines at the top."""
    lines = [f"# {c}" if c else "#" for line in comments for c in line.splitlines() or [""]]
    payload = schedule.payload
    lines += [
        f"name = {_value(schedule.name, 'name')}",
        f"description = {_value(schedule.description, 'description')}",
        f"payload = {_value('none' if payload is None else payload, 'payload')}",
    ]
    if schedule.source:
        lines.append(f"source = {_value(schedule.source, 'source')}")
    if schedule.segmentation:
        lines.append(f"segmentation = {_value(schedule.segmentation, 'segmentation')}")
    for i, phase in enumerate(schedule.phases):
        lines += ["", "[[phases]]", f"name = {_value(phase.name, 'phases.name')}"]
        if phase.description:
            lines.append(f"description = {_value(phase.description, 'phases.description')}")
        if schedule.units == "fraction":
            lines += [f"start = {_value(float(phase.start), 'start')}"]  # type: ignore[arg-type]
            lines += [f"end = {_value(float(phase.end), 'end')}"]  # type: ignore[arg-type]
        else:
            lines.append(f"start_frame = {int(phase.start_frame)}")  # type: ignore[arg-type]
            if phase.end_frame is not None:
                lines.append(f"end_frame = {int(phase.end_frame)}")
        lines.append(f"criterion = {_value(phase.criterion or 'none', f'phases[{i}]')}")
    if schedule.analysis:
        lines += ["", *_table("analysis", schedule.analysis)]
    return "\n".join(lines) + "\n"


def write_schedule(schedule: Schedule, path: str | Path, comments: Iterable[str] = ()) -> Path:
    """Write ``schedule`` to ``path`` (:func:`schedule_toml`); returns the path.

    Raises:
        ScheduleError: A value that TOML cannot hold.
        OSError: The file cannot be written.
    """
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(schedule_toml(schedule, comments), encoding="utf-8")
    return out
