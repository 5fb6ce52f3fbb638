"""Which phase schedule each method tracks a trial with.

By default the shipped schedule of the trial's task (:mod:`rhubm_qp.ik.phases`). A *schedules
folder* (``evaluate(..., schedules=DIR)``, ``rhubm-qp evaluate --schedules DIR``) holds
``<task>.toml`` files, e.g. the learned ones ``rhubm-qp analyse dominance`` writes; a task
without a file there keeps its shipped schedule. A method can carry its own folder as the
option ``schedules`` (``wln_cwm:schedules=OUT/schedules``), so that one evaluation compares
the same method with two schedules; the option is taken off before the method is built.

A schedule with a ``segmentation`` rule finds each trial's phases in its motion (the frames
the method tracks), :func:`rhubm_qp.ik.phases.schedule_for_trial`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rhubm_qp.evaluate.specs import EVALUATION_OPTIONS, MethodSpec
from rhubm_qp.exceptions import RhubmError, ScheduleError
from rhubm_qp.ik.phases import Schedule, Segmentation, schedule_for_trial

#: The method option naming a schedules folder.
SCHEDULES_OPTION = "schedules"  # one of rhubm_qp.evaluate.specs.EVALUATION_OPTIONS


def method_options(spec: MethodSpec) -> tuple[dict[str, Any], str | None]:
    """The method's constructor options (without the evaluation's own,
    :data:`~rhubm_qp.evaluate.specs.EVALUATION_OPTIONS`) and its own schedules folder (or None)."""
    options = dict(spec.options)
    folder = options.pop(SCHEDULES_OPTION, None)
    for key in EVALUATION_OPTIONS:
        options.pop(key, None)
    return options, None if folder is None else str(folder)


def check_schedules_folder(folder: str | Path) -> None:
    """Fail up front on a folder that is not one, or a ``.toml`` in it that does not load.

    Raises:
        RhubmError: Not a folder, or a schedule file with an error (the message names it).
    """
    from rhubm_qp.ik.phases import load_schedule

    path = Path(folder)
    if not path.is_dir():
        raise RhubmError(f"schedules {path}: not a folder of <task>.toml schedule files")
    for file in sorted(path.glob("*.toml")):
        try:
            load_schedule(file)
        except ScheduleError as exc:
            raise RhubmError(f"schedules {path}: {exc}") from None


def schedule_for(task: str, folder: str | Path | None) -> Schedule | None:
    """The schedule of ``task``: ``folder/<task>.toml`` if there is one, else the shipped one
    (None if the task has none)."""
    from rhubm_qp.ik.phases import available_schedules, load_schedule

    if folder is not None:
        path = Path(folder) / f"{task}.toml"
        if path.is_file():
            return load_schedule(path)
    return load_schedule(task) if task in available_schedules() else None


#: How a report names a schedule shipped with the package: ``shipped:<task>``.
SHIPPED_PREFIX = "shipped:"


def schedule_label(schedule: Schedule | None) -> str:
    """How reports name ``schedule``: ``shipped:<name>`` for a file shipped with the package
    (no machine path: a pip user's would be a site-packages path), else the file it was read
    from, else its name; ``""`` for none."""
    if schedule is None:
        return ""
    if not schedule.source:
        return schedule.name
    from rhubm_qp.ik.phases.loader import SCHEDULE_DIR

    path = Path(schedule.source)
    if path.parent.resolve() == SCHEDULE_DIR.resolve():
        return f"{SHIPPED_PREFIX}{path.stem}"
    return schedule.source


def as_given(label: str, folders: dict[str, str]) -> str:
    """``label`` with an absolute folder of ``folders`` (absolute -> as the user gave it)
    written back as given."""
    for absolute, given in folders.items():
        if label.startswith(absolute + "/") or label.startswith(absolute + "\\"):
            return str(Path(given) / label[len(absolute) + 1 :])
    return label


def trial_schedule(
    schedule: Schedule | None, hand: Any, time: Any
) -> tuple[Schedule | None, Segmentation | None]:
    """``schedule`` on the frames a method tracks (its phases from the motion if it has a
    segmentation rule), and that segmentation."""
    if schedule is None:
        return None, None
    return schedule_for_trial(schedule, hand, time)


__all__ = [
    "SCHEDULES_OPTION",
    "SHIPPED_PREFIX",
    "as_given",
    "check_schedules_folder",
    "method_options",
    "schedule_for",
    "schedule_label",
    "trial_schedule",
]
