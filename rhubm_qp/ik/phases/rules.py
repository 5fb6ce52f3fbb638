"""One segmentation rule per task: the same named phases on every trial, from the motion.

Each rule reads the smoothed palm-centre kinematics of :mod:`rhubm_qp.ik.phases.segmentation`
(speed, height, forward position, distances) and places the phase boundaries; it
raises :class:`~rhubm_qp.exceptions.PhaseNotPlacedError` when the trial does not show what it
looks for, and :func:`segment` then falls back to fractions of the trial, flagged.

**drink** (UE ADL "Drinking"; the phases of Murphy et al. 2006 and of the dissertation's
drinking task, P1-P5). The hand goes from the start to the cup, carries it to the mouth, tilts
it, carries it back and returns to the start: four movements (reaching, forward transport, back
transport, returning) around one dwell at the mouth.

1. The *mouth*: the hand's highest position. The hand is *at the mouth* while it is within
   :data:`AT_MOUTH_FRACTION` (10 %) of the start-to-mouth distance from that position; the
   drinking phase is that run of frames. Not placed if the hand rises less than
   :data:`MIN_RISE_M` above its start.
2. Forward transport: its peak is the fastest frame before the drinking phase; back transport:
   the fastest frame after it.
3. Reaching and returning: the most prominent speed peak (prominence >= 10 % of the trial's
   largest speed, peaks >= 150 ms apart) before the forward transport's peak, and after the back
   transport's. The grasp (reaching -> forward transport) and the release (back transport ->
   returning) are the slowest frames between the neighbouring peaks.
4. Onset and offset: where the speed crosses 2 % of the reaching and of the returning peak.

Phases: ``reach`` (start -> grasp), ``forward_transport`` (grasp -> at the mouth), ``drink`` (at
the mouth), ``back_transport`` (mouth -> release), ``return`` (release -> start).

**comb_hair** (UE ADL "Comb Hair": palm to the forehead, over the top of the head down to the
neck, back to the start).

1. Not placed if the hand rises less than :data:`MIN_RISE_M`.
2. The rise to the head: its peak is the fastest frame before the hand's highest position (the
   top of the head). The palm is on the forehead at the first minimum of the speed after that
   peak (prominence >= :data:`MINIMUM_PROMINENCE` of the largest speed).
3. The return: its peak is the fastest frame after the hand's most posterior position (the
   smallest forward coordinate after the top of the head: the back of the head or the neck).
   The hand leaves the neck at the last minimum of the speed before that peak; the combing
   stroke runs from the forehead to there.
4. Onset and offset: where the speed crosses 2 % of the rise's and of the return's peak.

Phases: ``to_head``, ``comb``, ``return``.

**reach_across**, **forward_reach** (UE ADL reaching tasks: one movement from the start to a
target touched with the fingertip). One speed peak; onset and offset at 2 % of it; the
movement split at the peak into ``acceleration`` and ``deceleration`` (the split behind the
"time to peak velocity" of reach-to-grasp kinematics: Alt Murphy et al. 2021, Table 2). Not
placed if the hand travels less than :data:`MIN_TRAVEL_M` between onset and offset.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np

from rhubm_qp.exceptions import PhaseNotPlacedError, ScheduleError
from rhubm_qp.ik.phases.segmentation import (
    REST_FRACTION,
    HandKinematics,
    Segmentation,
    end_of,
    fallback_segmentation,
    hand_kinematics,
    peaks,
    start_of,
    valley,
)

if TYPE_CHECKING:
    from rhubm_qp.ik.phases.schedule import Schedule

#: The hand must rise at least this much above its start to reach the mouth / the head [m].
MIN_RISE_M = 0.10
#: A reach must travel at least this far [m].
MIN_TRAVEL_M = 0.05
#: "At the mouth": within this fraction of the start-to-mouth distance of the highest point.
AT_MOUTH_FRACTION = 0.10
#: Smallest peak prominence of a movement, as a fraction of the trial's largest speed.
PEAK_PROMINENCE = 0.10
#: Smallest prominence of a speed minimum that ends a movement (fraction of the largest speed).
MINIMUM_PROMINENCE = 0.02

Placement = tuple[int, list[int], int]  # onset, interior boundaries, offset


@dataclass(frozen=True)
class SegmentationRule:
    """A task's rule: its name, the phases it finds (name -> description) and its function.

    ``place(kinematics) -> (onset, boundaries, offset)`` raises
    :class:`~rhubm_qp.exceptions.PhaseNotPlacedError` when it cannot place them.
    """

    name: str
    phases: Mapping[str, str]
    place: Callable[[HandKinematics], Placement]
    source: str

    @property
    def phase_names(self) -> tuple[str, ...]:
        return tuple(self.phases)


def _at_top(kin: HandKinematics, what: str) -> int:
    top = int(np.argmax(kin.height))
    if kin.height[top] < MIN_RISE_M:
        raise PhaseNotPlacedError(
            f"the hand rises only {100 * kin.height[top]:.1f} cm above its start "
            f"(at least {100 * MIN_RISE_M:.0f} cm expected to reach {what})"
        )
    return top


def _most_prominent(kin: HandKinematics, lo: int, hi: int, what: str) -> int:
    """The most prominent speed peak strictly inside ``(lo, hi)``."""
    found, prominence = peaks(kin, PEAK_PROMINENCE)
    inside = (found > lo) & (found < hi)
    if not inside.any():
        raise PhaseNotPlacedError(f"no speed peak of the {what} between frames {lo} and {hi}")
    return int(found[inside][np.argmax(prominence[inside])])


def _drink(kin: HandKinematics) -> Placement:
    s, n = kin.speed, kin.n
    top = _at_top(kin, "the mouth")
    pos = kin.position
    reach = float(np.linalg.norm(pos[top] - pos[0]))
    away = np.linalg.norm(pos - pos[top], axis=1) > AT_MOUTH_FRACTION * reach
    before, after = np.nonzero(away[:top])[0], np.nonzero(away[top:])[0]
    if before.size == 0 or after.size == 0:
        raise PhaseNotPlacedError("the trial starts or ends with the hand at the mouth")
    at_mouth, leaves = int(before[-1]) + 1, top + int(after[0])
    forward = int(np.argmax(s[: at_mouth + 1]))
    back = leaves + int(np.argmax(s[leaves:]))
    reaching = _most_prominent(kin, -1, forward, "reach to the cup")
    returning = _most_prominent(kin, back, n, "return to the start")
    grasp, release = valley(s, reaching, forward), valley(s, back, returning)
    onset = start_of(s, reaching, REST_FRACTION)
    offset = end_of(s, returning, REST_FRACTION)
    return onset, [grasp, at_mouth, leaves, release], offset


def _comb(kin: HandKinematics) -> Placement:
    s = kin.speed
    top = _at_top(kin, "the head")
    rise = int(np.argmax(s[: top + 1]))
    posterior = top + int(np.argmin(kin.forward[top:]))
    back = posterior + int(np.argmax(s[posterior:]))
    forehead = _minimum(kin, rise, back, "first", "after the peak of the rise to the head")
    neck = _minimum(kin, forehead, back, "last", "before the peak of the return")
    onset = start_of(s, rise, REST_FRACTION)
    offset = end_of(s, back, REST_FRACTION)
    return onset, [forehead, neck], offset


def _minimum(kin: HandKinematics, lo: int, hi: int, which: str, what: str) -> int:
    """The first or last local minimum of the speed strictly inside ``(lo, hi)`` (prominence
    >= :data:`MINIMUM_PROMINENCE` of the trial's largest speed)."""
    from scipy.signal import find_peaks

    found, _ = find_peaks(-kin.speed, prominence=MINIMUM_PROMINENCE * float(kin.speed.max()))
    inside = found[(found > lo) & (found < hi)]
    if inside.size == 0:
        raise PhaseNotPlacedError(f"the speed has no minimum {what} (frames {lo}-{hi})")
    return int(inside[0] if which == "first" else inside[-1])


def _reach(kin: HandKinematics) -> Placement:
    s = kin.speed
    peak = int(np.argmax(s))
    onset = start_of(s, peak, REST_FRACTION)
    offset = end_of(s, peak, REST_FRACTION)
    travel = float(np.linalg.norm(kin.position[offset] - kin.position[onset]))
    if travel < MIN_TRAVEL_M:
        raise PhaseNotPlacedError(
            f"the hand travels only {100 * travel:.1f} cm between onset and offset "
            f"(at least {100 * MIN_TRAVEL_M:.0f} cm expected of a reach)"
        )
    return onset, [peak], offset


_MURPHY = (
    "Murphy et al. 2006, J NeuroEng Rehabil 3:18 (phases); Alt Murphy et al. 2021, "
    "doi:10.1186/s12984-021-00895-3 (2 % onset/offset, 150 ms movement units)"
)
_REACH_PHASES = {
    "acceleration": "movement onset to the peak hand speed",
    "deceleration": "peak hand speed to the fingertip on the target (and the hold there)",
}

#: The rules by task name.
RULES: Mapping[str, SegmentationRule] = MappingProxyType(
    {
        "drink": SegmentationRule(
            "drink",
            {
                "reach": "from the start to grasping the cup (dissertation P1)",
                "forward_transport": "the cup to the mouth (P2)",
                "drink": "the hand at the mouth, tilting the cup (P3)",
                "back_transport": "the cup back onto the table (P4)",
                "return": "from releasing the cup back to the start (P5)",
            },
            _drink,
            _MURPHY,
        ),
        "comb_hair": SegmentationRule(
            "comb_hair",
            {
                "to_head": "from the start to the palm on the forehead",
                "comb": "over the top of the head down to the neck",
                "return": "from the neck back to the start",
            },
            _comb,
            "UE ADL README (task); " + _MURPHY,
        ),
        "reach_across": SegmentationRule(
            "reach_across", _REACH_PHASES, _reach, "UE ADL README (task); " + _MURPHY
        ),
        "forward_reach": SegmentationRule(
            "forward_reach", _REACH_PHASES, _reach, "UE ADL README (task); " + _MURPHY
        ),
    }
)


def segmentation_rule(name: str | SegmentationRule) -> SegmentationRule:
    """The rule called ``name``.

    Raises:
        ScheduleError: No such rule (the message lists them).
    """
    if isinstance(name, SegmentationRule):
        return name
    if name not in RULES:
        raise ScheduleError(f"unknown segmentation rule {name!r}; expected one of {sorted(RULES)}")
    return RULES[name]


def segment(
    rule: str | SegmentationRule,
    hand: Any,
    time: Any,
    *,
    fallback_fractions: Sequence[float] | None = None,
) -> Segmentation:
    """The phases of one trial by its task's rule (module docstring).

    Args:
        rule: A rule name (:data:`RULES`) or a :class:`SegmentationRule`.
        hand: Hand poses (N, 4, 4) or palm positions (N, 3), base frame [m].
        time: (N,) [s].
        fallback_fractions: Where the phases start if the rule cannot place them: P + 1
            fractions from 0 to 1 (default equal fractions).

    Raises:
        ScheduleError: Unknown rule or unusable input (shapes, times, a trial shorter than its
            phases). A trial the rule cannot read is not an error: it falls back, flagged.
    """
    chosen = segmentation_rule(rule)
    names = chosen.phase_names
    kin = hand_kinematics(hand, time)
    try:
        onset, bounds, offset = chosen.place(kin)
        starts = (0, *bounds)
        ordered = (
            all(b > a for a, b in itertools.pairwise(starts))
            and (len(starts) == 1 or onset < starts[1])
            and starts[-1] < offset <= kin.n - 1
        )
        if not ordered:
            raise PhaseNotPlacedError(
                f"boundaries out of order: onset {onset}, boundaries {bounds}, offset {offset}"
            )
        return Segmentation(chosen.name, names, starts, kin.n, onset, offset)
    except PhaseNotPlacedError as exc:
        return fallback_segmentation(chosen.name, names, kin.n, str(exc), fallback_fractions)


def schedule_for_trial(
    schedule: Schedule, hand: Any, time: Any
) -> tuple[Schedule, Segmentation | None]:
    """``schedule`` on one trial: with a ``segmentation`` rule, the trial's own phases (the
    schedule's fractions are the fallback); without, the schedule unchanged and None.

    Raises:
        ScheduleError: As :func:`segment`, or phase names that differ from the rule's.
    """
    if schedule.segmentation is None:
        return schedule, None
    fractions = None
    if schedule.units == "fraction":
        fractions = [float(p.start) for p in schedule.phases] + [1.0]  # type: ignore[arg-type]
    found = segment(schedule.segmentation, hand, time, fallback_fractions=fractions)
    return found.apply(schedule), found


__all__ = [
    "AT_MOUTH_FRACTION",
    "MINIMUM_PROMINENCE",
    "MIN_RISE_M",
    "MIN_TRAVEL_M",
    "PEAK_PROMINENCE",
    "RULES",
    "SegmentationRule",
    "schedule_for_trial",
    "segment",
    "segmentation_rule",
]
