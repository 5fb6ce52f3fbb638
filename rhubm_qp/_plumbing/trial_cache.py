"""Measured trials kept on disk, keyed by what made them.

Reading a UE ADL trial (markers -> calibration -> fitted joint angles) costs more than tracking
it with three methods. A user who compares methods re-runs ``evaluate`` on the same data many
times, and ``rhubm-qp crossval --learn schedules`` reads every trial twice. So each measured
trial is kept as a :class:`CachedTrial` (what tracking, scoring and the report read of it: the
model, the measured angles and flags, the times, the fit residuals and the flag reasons; about
200 kB per trial), a pickle named by its **key**.

**The key** (:meth:`~rhubm_qp.datasets.UEADL.measure_key`) hashes everything the measurement
read or ran: the bytes of the trial's file, of the participant's static trial and of every
movement trial of that arm (the SCoRE shoulder centre pools them), of ``ADLinfo.xlsx``; the
data set's options (filter, gap cap, fit weights, thorax shape); the source of every module of
the measurement, :data:`~rhubm_qp._plumbing.fingerprint.PIPELINE_VERSION` and the numpy/scipy
versions (:mod:`rhubm_qp._plumbing.fingerprint`). Any change gives another key, so a stale entry is
never found; old entries are simply never read again (delete the folder to reclaim the space). A
cached trial's numbers are those of the trial itself (pickled arrays, bit for bit).

**Where.** ``$RHUBM_QP_CACHE`` if set (a folder; ``off``, ``0``, ``no`` or ``false`` turns the
cache off), else ``$XDG_CACHE_HOME/rhubm-qp/measured``, else ``~/.cache/rhubm-qp/measured``
(:func:`default_cache_dir`). ``rhubm-qp evaluate --no-cache`` / ``evaluate(cache=False)``
turn it off for one run, ``--cache DIR`` / ``cache=DIR`` put it elsewhere.

**Safety.** A file is written whole (a temporary name, then a rename), so two processes racing
on one key leave one complete file; an entry that cannot be read, or whose stored key differs
from its name, counts as absent.
"""

from __future__ import annotations

import os
import pickle
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

#: The environment variable naming the cache folder (or ``off``).
CACHE_ENV = "RHUBM_QP_CACHE"
_OFF = frozenset({"", "0", "off", "no", "false", "none"})


@dataclass(frozen=True, eq=False)
class CachedTrial:
    """What tracking, scoring and the report read of a trial (a data set trial's attributes).

    Attributes:
        participant, task, number, side: Which trial.
        subject, model: The participant's subject and model.
        time: (N,) [s]; q: (N, 10) measured joint angles [rad]; flags: (N,) unreliable frames.
        fit: The marker-fit residuals per frame (``elbow_error`` ... as the trial's).
        metadata: The trial's metadata (``flag_reasons``, notes, sources; a plain dict).
        path: The raw file the trial was measured from.
    """

    participant: str
    task: str
    number: int
    side: str
    subject: Any
    model: Any
    time: Array
    q: Array
    flags: NDArray[np.bool_]
    fit: Any
    metadata: dict[str, Any] = field(default_factory=dict)
    path: Path | None = None

    @cached_property
    def hand(self) -> Array:
        """(N, 4, 4) hand pose from the forward kinematics of :attr:`q` (base frame)."""
        return np.asarray(self.model.hand_pose(self.q))

    @classmethod
    def of(cls, trial: Any) -> CachedTrial:
        """The cached form of a loaded trial."""
        return cls(
            str(trial.participant),
            str(trial.task),
            int(trial.number),
            str(getattr(trial, "side", "R")),
            trial.subject,
            trial.model,
            np.asarray(trial.time),
            np.asarray(trial.q),
            np.asarray(trial.flags, bool),
            trial.fit,
            dict(getattr(trial, "metadata", None) or {}),
            getattr(trial, "path", None),
        )


class TrialCache:
    """A folder of :class:`CachedTrial` pickles, one file per key (module docstring)."""

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)

    def path(self, key: str) -> Path:
        """The file of ``key``."""
        return self.folder / f"{key}.pkl"

    def put(self, key: str, trial: Any) -> CachedTrial:
        """Keep ``trial`` under ``key``; returns what was kept. A folder that cannot be written
        is no error (the cache only saves time): nothing is kept then."""
        cached = trial if isinstance(trial, CachedTrial) else CachedTrial.of(trial)
        path = self.path(key)
        tmp = path.with_name(f"{path.stem}.{os.getpid()}.tmp")
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            tmp.write_bytes(pickle.dumps((key, cached), protocol=pickle.HIGHEST_PROTOCOL))
            tmp.replace(path)  # whole files only, even if two processes race
        except OSError:
            tmp.unlink(missing_ok=True)
        return cached

    def get(self, key: str) -> CachedTrial | None:
        """The trial kept under ``key``, or None (absent, unreadable or not of this key)."""
        try:
            stored, cached = pickle.loads(self.path(key).read_bytes())
        except FileNotFoundError:
            return None
        except Exception:  # a truncated or foreign file is a miss, never an error
            return None
        return cached if stored == key and isinstance(cached, CachedTrial) else None


def default_cache_dir() -> Path | None:
    """The cache folder of this user (module docstring), or None when ``$RHUBM_QP_CACHE``
    turns the cache off."""
    value = os.environ.get(CACHE_ENV)
    if value is not None:
        return None if value.strip().lower() in _OFF else Path(value).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "rhubm-qp" / "measured"


def resolve_cache(cache: bool | str | Path | None) -> str | None:
    """The cache folder a run uses: ``True``/None the default (:func:`default_cache_dir`),
    ``False`` none, a path that folder."""
    if cache is False:
        return None
    if cache is None or cache is True:
        found = default_cache_dir()
        return None if found is None else str(found)
    return str(Path(cache).expanduser())


def load_trial(
    dataset: Any, participant: str, task: str, number: int, side: str, cache: str | None
) -> Any:
    """A data set's trial, from ``cache`` when it holds this trial's key, else measured (and
    kept there). A data set without ``measure_key`` (a folder of ``.mot`` files, cheap to read)
    is always read."""
    key = None
    if cache is not None and hasattr(dataset, "measure_key"):
        key = dataset.measure_key(participant, task, number, side)
    if key is not None:
        store = TrialCache(cache)  # type: ignore[arg-type]
        found = store.get(key)
        if found is not None:
            return found
        return store.put(key, dataset.load(participant, task, number, side=side))
    return dataset.load(participant, task, number, side=side)


__all__ = [
    "CACHE_ENV",
    "CachedTrial",
    "TrialCache",
    "default_cache_dir",
    "load_trial",
    "resolve_cache",
]
