"""Phases found in the motion: a trial split at its phase boundaries from the hand's kinematics.

The hand is the palm centre of the model (the hand pose the tracker follows, base frame: x
forward, y up, z right [m]). Its position is low-passed (4th-order Butterworth, zero phase,
6 Hz, :data:`CUTOFF_HZ`) and differentiated (``numpy.gradient`` over the trial's time): the *speed*
[m/s], the *height* (y), the *forward position* (x) and the *distance to the start position*
are what the per-task rules of :mod:`rhubm_qp.ik.phases.rules` read.

The vocabulary follows the kinematic studies of the drinking task (Murphy, Sunnerhagen, Johnels
and Willen 2006, J NeuroEng Rehabil 3:18, doi:10.1186/1743-0003-3-18: reaching, forward
transport, drinking, back transport, returning; Alt Murphy et al. 2021, J NeuroEng Rehabil,
doi:10.1186/s12984-021-00895-3, Table 2: movement onset and offset where the speed crosses 2 %
of the peak speed of the first and of the last movement, movement units from the tangential
speed with peaks at least 150 ms apart):

* a *movement* is a speed peak; it *starts* at the last frame before its peak where the speed
  is at most a fraction of the peak's speed, and *ends* at the first frame after it where the
  speed is at most that fraction (:func:`start_of`, :func:`end_of`);
* two movements that follow each other without a rest meet at the slowest frame between their
  peaks (:func:`valley`).

A :class:`Segmentation` covers the whole trial: phase ``i`` runs from ``starts[i]`` to
``starts[i + 1]`` (the last to the end), so the frames of rest before the movement onset belong
to the first phase and those after the offset to the last (the tracker needs a criterion on
every frame; at rest the hand does not move, and the criterion does nothing). ``onset`` and
``offset`` bound the movement itself: the chapter-5 analysis time-normalises each phase between
them, so that a second of rest does not stretch the first phase. When a rule cannot place its
boundaries the segmentation falls back to equal fractions of the trial (or the fractions it is
given), ``fallback`` True and ``reason`` saying why.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.exceptions import PhaseNotPlacedError, ScheduleError

if TYPE_CHECKING:
    from rhubm_qp.ik.phases.schedule import Schedule

Array = NDArray[np.float64]

#: Low-pass cut-off of the palm position before differentiation [Hz].
CUTOFF_HZ = 6.0
#: Movement onset and offset: the speed at most this fraction of the movement's peak speed
#: (2 %, Alt Murphy et al. 2021).
REST_FRACTION = 0.02
#: Peaks closer than this are one movement unit [s] (Alt Murphy et al. 2021: 150 ms).
MIN_PEAK_SEPARATION_S = 0.15


@dataclass(frozen=True)
class HandKinematics:
    """The smoothed palm-centre kinematics the rules read.

    Attributes:
        time: (N,) [s].
        position: (N, 3) low-passed palm centre, base frame [m] (x forward, y up, z right).
        speed: (N,) tangential speed [m/s].
        rate: Frame rate [Hz].
    """

    time: Array
    position: Array
    speed: Array
    rate: float

    @property
    def n(self) -> int:
        return int(self.time.size)

    @property
    def height(self) -> Array:
        """(N,) height above the start [m]."""
        return np.asarray(self.position[:, 1] - self.position[0, 1])

    @property
    def forward(self) -> Array:
        """(N,) forward position relative to the start [m]."""
        return np.asarray(self.position[:, 0] - self.position[0, 0])

    @property
    def distance_to_start(self) -> Array:
        """(N,) distance from the start position [m]."""
        return np.asarray(np.linalg.norm(self.position - self.position[0], axis=1))


def hand_kinematics(hand: Any, time: Any, cutoff_hz: float = CUTOFF_HZ) -> HandKinematics:
    """Palm-centre kinematics from hand poses (N, 4, 4) or positions (N, 3) [m] and times [s].

    Non-finite positions are bridged by linear interpolation before filtering; a trial too
    short for the filter (<= 15 frames) is differentiated unfiltered.

    Raises:
        ScheduleError: Wrong shapes, fewer than 3 frames, times not strictly increasing, or no
            finite position.
    """
    arr = np.asarray(hand, dtype=float)
    pos = arr[:, :3, 3] if arr.ndim == 3 and arr.shape[1:] == (4, 4) else arr
    t = np.asarray(time, dtype=float).reshape(-1)
    if pos.ndim != 2 or pos.shape[1] != 3:
        raise ScheduleError(f"hand: expected poses (N, 4, 4) or positions (N, 3), got {arr.shape}")
    if t.size != pos.shape[0]:
        raise ScheduleError(f"time: {t.size} samples for {pos.shape[0]} hand frames")
    if t.size < 3:
        raise ScheduleError(f"hand: {t.size} frame(s); finding phases needs at least 3")
    if not (np.all(np.isfinite(t)) and np.all(np.diff(t) > 0.0)):
        raise ScheduleError("time: expected finite, strictly increasing times [s]")
    finite = np.all(np.isfinite(pos), axis=1)
    if not finite.any():
        raise ScheduleError("hand: no finite position")
    pos = pos.copy()
    if not finite.all():
        for c in range(3):
            pos[~finite, c] = np.interp(t[~finite], t[finite], pos[finite, c])
    rate = float(1.0 / np.median(np.diff(t)))
    if t.size > 15 and cutoff_hz < 0.5 * rate:
        from scipy.signal import butter, filtfilt

        b, a = butter(4, cutoff_hz / (0.5 * rate))
        pos = filtfilt(b, a, pos, axis=0)
    speed = np.linalg.norm(np.gradient(pos, t, axis=0), axis=1)
    return HandKinematics(t, pos, speed, rate)


@dataclass(frozen=True)
class Segmentation:
    """The phases of one trial (module docstring).

    Attributes:
        rule: The rule's name (``"drink"``, ...).
        phases: Phase names, in order.
        starts: First frame of each phase, (P,) int; ``starts[0] == 0``.
        n_frames: Frames of the trial.
        onset: First frame of the movement (``starts[0] <= onset < starts[1]``).
        offset: Last frame of the movement (``starts[-1] < offset <= n_frames - 1``).
        fallback: True if the rule could not place the boundaries (equal fractions instead).
        reason: Why the rule fell back ("" otherwise).
    """

    rule: str
    phases: tuple[str, ...]
    starts: tuple[int, ...]
    n_frames: int
    onset: int
    offset: int
    fallback: bool = False
    reason: str = ""

    def __post_init__(self) -> None:
        s, n = self.starts, self.n_frames
        ok = (
            len(s) == len(self.phases) >= 1
            and s[0] == 0
            and all(b > a for a, b in itertools.pairwise(s))
            and s[-1] < n
            and s[0] <= self.onset
            and (len(s) == 1 or self.onset < s[1])
            and s[-1] < self.offset <= n - 1
        )
        if not ok:
            raise ScheduleError(
                f"segmentation {self.rule!r}: phase starts {list(s)} with onset {self.onset} "
                f"and offset {self.offset} do not fit a trial of {n} frames (expected "
                "0 = start[0] <= onset < start[1] < ... < start[-1] < offset <= N - 1)"
            )

    @property
    def boundaries(self) -> tuple[int, ...]:
        """Interior boundaries: the first frame of every phase but the first."""
        return self.starts[1:]

    def fractions(self) -> tuple[float, ...]:
        """Phase starts as fractions of the trial (P + 1,), 0 first and 1 last."""
        return (*(s / self.n_frames for s in self.starts), 1.0)

    def movement_edges(self) -> tuple[int, ...]:
        """Phase edges within the movement (P + 1,), frames relative to ``onset``: 0, the
        interior boundaries, ``offset - onset`` (for the chapter-5 time normalisation)."""
        return (0, *(b - self.onset for b in self.boundaries), self.offset - self.onset)

    def apply(self, schedule: Schedule) -> Schedule:
        """``schedule`` with these phase starts (:meth:`Schedule.with_frames`; a frame schedule
        with no rule left to apply), its phase names checked against the rule's."""
        names = tuple(p.name for p in schedule.phases)
        if names != self.phases:
            raise ScheduleError(
                f"schedule {schedule.name!r} ({schedule.source or 'in code'}) has phases "
                f"{list(names)}, the segmentation rule {self.rule!r} finds {list(self.phases)}"
            )
        return replace(schedule.with_frames(self.starts), segmentation=None)


def fallback_segmentation(
    rule: str,
    phases: Sequence[str],
    n_frames: int,
    reason: str,
    fractions: Sequence[float] | None = None,
) -> Segmentation:
    """Phases at ``fractions`` of the trial (P + 1 values from 0 to 1; default equal), the
    movement taken as the whole trial, flagged with ``reason``.

    Fractions map to frames as ``floor(fraction * n_frames + 0.5)`` (as
    :meth:`Schedule.phase_at`). A trial with fewer frames than phases cannot be split.
    """
    p = len(phases)
    fr = [k / p for k in range(p + 1)] if fractions is None else [float(f) for f in fractions]
    if len(fr) != p + 1:
        raise ScheduleError(f"fallback fractions: expected {p + 1}, got {len(fr)}")
    if n_frames < p + 1:
        raise ScheduleError(
            f"segmentation {rule!r}: a trial of {n_frames} frames cannot hold {p} phases"
        )
    starts = [math.floor(f * n_frames + 0.5) for f in fr[:-1]]
    starts[0] = 0
    for i in range(1, p):  # keep every phase at least one frame long
        starts[i] = min(max(starts[i], starts[i - 1] + 1), n_frames - 1 - (p - 1 - i))
    return Segmentation(rule, tuple(phases), tuple(starts), n_frames, 0, n_frames - 1, True, reason)


# ------------------------------------------------------------ the rules' building blocks
def start_of(speed: Array, peak: int, fraction: float, lo: int = 0) -> int:
    """Last frame in ``[lo, peak]`` where the speed is at most ``fraction`` of its value at
    ``peak`` (where the movement of that peak starts).

    Raises:
        PhaseNotPlacedError: The speed never falls that low before the peak.
    """
    found = np.nonzero(speed[lo : peak + 1] <= fraction * speed[peak])[0]
    if found.size == 0:
        raise PhaseNotPlacedError(
            f"the speed never falls to {100 * fraction:.0f} % of its peak "
            f"({speed[peak]:.2f} m/s at frame {peak}) before it"
        )
    return lo + int(found[-1])


def end_of(speed: Array, peak: int, fraction: float, hi: int | None = None) -> int:
    """First frame in ``[peak, hi)`` where the speed is at most ``fraction`` of its value at
    ``peak`` (where the movement of that peak ends).

    Raises:
        PhaseNotPlacedError: The speed never falls that low after the peak.
    """
    stop = speed.size if hi is None else hi
    found = np.nonzero(speed[peak:stop] <= fraction * speed[peak])[0]
    if found.size == 0:
        raise PhaseNotPlacedError(
            f"the speed never falls to {100 * fraction:.0f} % of its peak "
            f"({speed[peak]:.2f} m/s at frame {peak}) after it"
        )
    return peak + int(found[0])


def valley(speed: Array, a: int, b: int) -> int:
    """The slowest frame in ``[a, b]`` (where two movements meet)."""
    return a + int(np.argmin(speed[a : b + 1]))


def peaks(kin: HandKinematics, prominence: float) -> tuple[NDArray[np.int64], Array]:
    """Speed peaks (frames) with a prominence of at least ``prominence`` times the largest
    speed, at least :data:`MIN_PEAK_SEPARATION_S` apart, and their prominences [m/s]."""
    from scipy.signal import find_peaks

    distance = max(1, round(MIN_PEAK_SEPARATION_S * kin.rate))
    found, props = find_peaks(
        kin.speed, prominence=prominence * float(kin.speed.max()), distance=distance
    )
    return found.astype(np.int64), np.asarray(props["prominences"], float)


__all__ = [
    "CUTOFF_HZ",
    "MIN_PEAK_SEPARATION_S",
    "REST_FRACTION",
    "HandKinematics",
    "Segmentation",
    "end_of",
    "fallback_segmentation",
    "hand_kinematics",
    "peaks",
    "start_of",
    "valley",
]
