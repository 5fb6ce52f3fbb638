"""Exact phase frames: fraction schedules on trials of a few frames, the drink rule on a
synthetic speed profile whose every boundary is known in closed form, and the low-pass of the
hand's kinematics against the Butterworth response."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rhubm_qp.ik.phases import HandKinematics, Phase, Schedule, hand_kinematics, load_schedule
from rhubm_qp.ik.phases.rules import AT_MOUTH_FRACTION, RULES


# ------------------------------------------------------------------- fraction schedules
@pytest.mark.parametrize(
    ("n", "starts"),
    [
        (7, (0, 1, 3, 4, 6)),  # 1.4, 2.8, 4.2, 5.6 frames: to the nearest
        (9, (0, 2, 4, 5, 7)),  # 1.8, 3.6, 5.4, 7.2
        (10, (0, 2, 4, 6, 8)),  # whole frames
    ],
)
def test_a_fraction_schedule_starts_each_phase_on_the_nearest_frame(n, starts):
    table = load_schedule("drink").phase_at(n)  # equal fifths
    assert table.bounds == tuple(zip(starts, (*starts[1:], n), strict=True))
    assert [int(np.count_nonzero(table.index == i)) for i in range(5)] == list(
        np.diff((*starts, n))
    )


def test_a_fraction_half_way_between_two_frames_starts_on_the_later_one():
    """``floor(f n + 0.5)``: a boundary at 2.5 frames starts on frame 3."""
    phases = tuple(
        Phase(f"P{i}", None, start=a, end=b)
        for i, (a, b) in enumerate([(0.0, 0.25), (0.25, 0.5), (0.5, 0.75), (0.75, 1.0)])
    )
    table = Schedule("quarters", "", None, phases).phase_at(10)
    assert table.bounds == ((0, 3), (3, 5), (5, 8), (8, 10))


def test_a_fallback_segmentation_rounds_its_fractions_as_the_schedule_does():
    from rhubm_qp.ik.phases.segmentation import fallback_segmentation

    names = ("reach", "forward_transport", "drink", "back_transport", "return")
    assert fallback_segmentation("drink", names, 9, "test").starts == (0, 2, 4, 5, 7)
    quarters = fallback_segmentation("comb_hair", ("a", "b", "c"), 10, "t", (0, 0.25, 0.75, 1))
    assert quarters.starts == (0, 3, 8)


# --------------------------------------------------------------- the drink rule, exactly
RATE = 100.0
START = np.array([0.0, 0.0, 0.0])
CUP = np.array([0.30, 0.0, 0.05])
MOUTH = np.array([0.12, 0.38, -0.10])
#: (first frame, last frame, from, to) of the four movements; the hand rests in between
MOVES = (
    (20, 80, START, CUP),
    (100, 160, CUP, MOUTH),
    (220, 280, MOUTH, CUP),
    (300, 360, CUP, START),
)
N = 400


def _drink_kinematics() -> HandKinematics:
    """Minimum-jerk movements (``s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5``) with rests between,
    their speed in closed form: ``|b - a| / T * 30 tau^2 (1 - tau)^2``, exactly 0 at rest."""
    frames = np.arange(N)
    pos = np.tile(START, (N, 1))
    speed = np.zeros(N)
    for first, last, a, b in MOVES:
        inside = (frames >= first) & (frames <= last)
        tau = (frames[inside] - first) / (last - first)
        pos[inside] = a + np.outer(10 * tau**3 - 15 * tau**4 + 6 * tau**5, b - a)
        duration = (last - first) / RATE
        speed[inside] = np.linalg.norm(b - a) / duration * 30 * tau**2 * (1 - tau) ** 2
        pos[frames > last] = b
    return HandKinematics(frames / RATE, pos, speed, RATE)


def _min_jerk_inverse(value: float) -> float:
    """tau in [0, 1] with 10 tau^3 - 15 tau^4 + 6 tau^5 = value (bisection; it increases)."""
    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if 10 * mid**3 - 15 * mid**4 + 6 * mid**5 < value else (lo, mid)
    return (lo + hi) / 2


def test_the_drink_rule_places_every_boundary_on_its_closed_form_frame():
    kin = _drink_kinematics()
    onset, bounds, offset = RULES["drink"].place(kin)
    # onset: the last frame before the reach's peak (frame 50) at most 2 % of its speed:
    # 16 tau^2 (1 - tau)^2 <= 0.02, tau <= 0.0367 = 2.2 of its 60 frames -> frame 20 + 2
    tau = (1 - math.sqrt(1 - math.sqrt(0.02))) / 2
    assert onset == 20 + math.floor(60 * tau) == 22
    # offset: the first frame after the return's peak at most 2 %: 300 + ceil(60 (1 - tau))
    assert offset == 300 + math.ceil(60 * (1 - tau)) == 358
    # grasp and release: the slowest frames between the peaks, the first frames at rest
    assert (bounds[0], bounds[3]) == (80, 280)
    # at the mouth: the first frame of the run within 10 % of the start-to-mouth distance of
    # the highest point (frame 160, where the hand arrives); it leaves on the first frame after
    # it that is farther. On the way up the distance is |M - C| (1 - s(tau)), on the way back
    # |M - C| s(tau): s(tau) = 1 - r and s(tau) = r with r = 0.1 |M| / |M - C|, by bisection
    top = 160
    assert np.argmax(kin.height) == top
    near = AT_MOUTH_FRACTION * np.linalg.norm(MOUTH - START)
    r = near / np.linalg.norm(MOUTH - CUP)
    up, down = _min_jerk_inverse(1 - r), _min_jerk_inverse(r)  # 0.7612, 0.2388
    assert (bounds[1], bounds[2]) == (100 + math.ceil(60 * up), 220 + math.floor(60 * down) + 1)
    assert (bounds[1], bounds[2]) == (146, 235)
    dist = np.linalg.norm(kin.position - MOUTH, axis=1)
    assert dist[bounds[1]] <= near < dist[bounds[1] - 1]  # inside the rule, one before not


# -------------------------------------------------------------------------- the low-pass
def test_the_hand_is_low_passed_at_6_hz_by_a_4th_order_butterworth_both_ways():
    """Sines of 2, 6 and 12 Hz through the kinematics' filter: each keeps the amplitude
    ``|H|^2 = 1 / (1 + (tan(pi f / fs) / tan(pi fc / fs))^8)`` of a 4th-order digital
    Butterworth (bilinear, pre-warped) run forward and back, with fc the documented 6 Hz: the
    6 Hz one exactly halved."""
    t = np.arange(3000) / RATE
    freqs = np.array([2.0, 6.0, 12.0])
    pos = 0.05 * np.sin(2 * np.pi * freqs[None, :] * t[:, None])
    kin = hand_kinematics(pos, t)
    middle = slice(1000, 2000)  # 10 s: whole periods of each, far from the ends
    for c, f in enumerate(freqs):
        arg = 2 * np.pi * f * t[middle]
        x = kin.position[middle, c]
        amplitude = np.hypot(2 * np.mean(x * np.sin(arg)), 2 * np.mean(x * np.cos(arg)))
        ratio = math.tan(math.pi * f / RATE) / math.tan(math.pi * 6.0 / RATE)
        assert amplitude / 0.05 == pytest.approx(1 / (1 + ratio**8), abs=1e-4), f
