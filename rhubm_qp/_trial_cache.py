"""Measured trials kept on disk between two parallel passes over a data set.

Reading a UE ADL trial (markers -> calibration -> fitted joint angles) is most of the cost of
every command; ``rhubm-qp crossval --learn schedules`` reads every trial twice, once to learn
(the phases and criteria of every participant) and once to track the held-out participants.
The first pass's workers :meth:`TrialCache.put` what tracking needs (a :class:`CachedTrial`:
the model, the measured angles and flags, the times and the fit residuals; a few hundred kB per
trial) into a folder; the second pass's workers :meth:`TrialCache.get` it instead of reading the
markers again. The numbers are those of the trial itself (pickled arrays, bit for bit).
"""

from __future__ import annotations

import pickle
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class CachedTrial:
    """What tracking and scoring read of a trial (the attributes of a data set's trial)."""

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

    @cached_property
    def hand(self) -> Array:
        """(N, 4, 4) hand pose from the forward kinematics of :attr:`q` (base frame)."""
        return np.asarray(self.model.hand_pose(self.q))


class TrialCache:
    """A folder of :class:`CachedTrial` pickles, one file per trial."""

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)

    def _path(self, participant: str, task: str, number: int, side: str) -> Path:
        return self.folder / f"{participant}_{task}_{int(number)}_{side}.pkl"

    def put(self, trial: Any) -> None:
        side = str(getattr(trial, "side", "R"))
        cached = CachedTrial(
            str(trial.participant),
            str(trial.task),
            int(trial.number),
            side,
            trial.subject,
            trial.model,
            np.asarray(trial.time),
            np.asarray(trial.q),
            np.asarray(trial.flags, bool),
            trial.fit,
        )
        self.folder.mkdir(parents=True, exist_ok=True)
        path = self._path(cached.participant, cached.task, cached.number, side)
        tmp = path.with_suffix(".tmp")
        tmp.write_bytes(pickle.dumps(cached, protocol=pickle.HIGHEST_PROTOCOL))
        tmp.replace(path)  # whole files only, even if two processes race

    def get(self, participant: str, task: str, number: int, side: str) -> CachedTrial | None:
        path = self._path(participant, task, number, side)
        if not path.is_file():
            return None
        cached = pickle.loads(path.read_bytes())
        return cached if isinstance(cached, CachedTrial) else None


__all__ = ["CachedTrial", "TrialCache"]
