"""A :class:`~rhubm_qp.body.subject.Subject` from a static trial, reconciled with tape measures.

**Which lengths win.** The static trial's landmark distances: upper arm = GH centre to the
epicondyle midpoint, forearm = epicondyle midpoint to styloid midpoint, hand = styloid midpoint
to the metacarpal marker (``RFB``; the palm centre is taken there: Winter's half hand length),
shoulder offset = lateral distance of the GH centre from the sternum. They win over the tape
measures of ``ADLinfo.xlsx`` because the model's lengths are distances between *joint centres*
and the fitted model must put its elbow and wrist where the measured joint centres are: a tape
runs between surface landmarks and is read to 5 mm. On the eight shipped participants the tape
upper arm exceeds the GH-to-elbow distance by 12 to 81 mm (median 26 mm; ADL003: 315 vs
283 mm): it starts at the acromion, which lies 5-7 cm above the GH centre. The tape forearm
agrees with the epicondyle-to-styloid distance within -25..+6 mm. The tape values are kept in
the metadata with their differences; a difference above :data:`TAPE_TOLERANCE` is noted there
as a warning (ADL001 +41 mm, ADL006 +81 mm).

The torso height (lumbar base to shoulder) has no landmark in a seated upper-body marker set and
comes from the stature ratio (:mod:`rhubm_qp.body.subject`).

**Implausible anthropometrics.** A height and mass whose body-mass index lies outside
:data:`PLAUSIBLE_BMI` (13-60 kg/m^2; 220 "kg" at 1.80 m is 68: pounds) are used as given, with
a warning naming the BMI.

**Missing anthropometrics.** Where height or mass are empty (ADLinfo.xlsx rows without data),
height falls back to the arm length over the Drillis-Contini ratios, ``(upper_arm + forearm) /
(0.186 + 0.146)``, and mass to the dissertation's Table 3.2 mean body-mass index, 66.1 kg /
(1.643 m)^2 = 24.5 kg/m^2, times height squared. The metadata says which values are such
defaults.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

from rhubm_qp.body.subject import LENGTH_RATIOS, Subject

#: Tape minus landmark length above which a warning is recorded [m].
TAPE_TOLERANCE = 0.04
#: Table 3.2 mean body-mass index [kg/m^2] (66.1 kg, 1.643 m).
DEFAULT_BMI = 66.1 / 1.643**2
#: Body-mass indices [kg/m^2] outside which a given height and mass are warned about (a mass
#: in pounds, a height in feet): adult BMIs below 13 or above 60 are extremely rare; the eight
#: shipped participants lie within 17-34.
PLAUSIBLE_BMI = (13.0, 60.0)


@dataclass(frozen=True)
class SubjectFromData:
    """A subject and where each of its numbers came from.

    Attributes:
        subject: The subject.
        sources: Field -> ``"static"``, the table the height and mass came from (``"ADLinfo"``,
            ``"participants.csv"``: ``source``), ``"stature ratio"`` or a default's description.
        tape: Tape lengths [m] (``upper_arm``, ``forearm``) when given.
        tape_minus_static: Their differences to the landmark lengths [m].
        warnings: Human-readable notes (large tape differences, defaults used).
    """

    subject: Subject
    sources: Mapping[str, str]
    tape: Mapping[str, float] = field(default_factory=dict)
    tape_minus_static: Mapping[str, float] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()


def _number(value: Any) -> float | None:
    try:
        number = float(value)
    except (TypeError, ValueError):
        return None
    return number if math.isfinite(number) and number > 0 else None


def subject_from_static(
    static_lengths: Mapping[str, float],
    height: Any = None,
    mass: Any = None,
    tape_upper_arm: Any = None,
    tape_forearm: Any = None,
    name: str = "",
    source: str = "ADLinfo",
) -> SubjectFromData:
    """Build a subject from landmark lengths, with optional stature, mass and tapes.

    Args:
        static_lengths: ``upper_arm``, ``forearm``, ``hand``, ``shoulder_offset`` [m] (e.g.
            :attr:`~rhubm_qp.datasets.mocap.calibration.Calibration.static_lengths`).
        height: Stature [m] or None/empty.
        mass: Body mass [kg] or None/empty.
        tape_upper_arm, tape_forearm: Tape lengths [m] or None/empty.
        name: Participant id.
        source: Where ``height`` and ``mass`` were read (the ``sources`` entry of a given one):
            ``"ADLinfo"`` (a UE ADL row, the default), ``"participants.csv"`` (a lab folder).

    Raises:
        InvalidSubjectError: The lengths are inconsistent (see :class:`Subject`).
    """
    lengths = {
        k: float(static_lengths[k]) for k in ("upper_arm", "forearm", "hand", "shoulder_offset")
    }
    sources = {k: "static" for k in lengths}
    warnings: list[str] = []
    h = _number(height)
    if h is None:
        h = (lengths["upper_arm"] + lengths["forearm"]) / (
            LENGTH_RATIOS["upper_arm"] + LENGTH_RATIOS["forearm"]
        )
        sources["height"] = "default: (upper_arm + forearm) / (0.186 + 0.146)"
        warnings.append(f"height missing: {h:.3f} m from the arm length (Drillis-Contini ratios)")
    else:
        sources["height"] = source
    m = _number(mass)
    if m is None:
        m = DEFAULT_BMI * h**2
        sources["mass"] = "default: 24.5 kg/m^2 x height^2 (Table 3.2 mean BMI)"
        warnings.append(f"mass missing: {m:.1f} kg from the Table 3.2 mean BMI")
    else:
        sources["mass"] = source
        bmi = m / h**2
        if not PLAUSIBLE_BMI[0] <= bmi <= PLAUSIBLE_BMI[1]:
            warnings.append(
                f"mass {m:g} kg at height {h:g} m is a BMI of {bmi:.1f} kg/m^2, outside "
                f"{PLAUSIBLE_BMI[0]:g}-{PLAUSIBLE_BMI[1]:g}: is the mass in pounds or the height "
                "in another unit? (used as given)"
            )
    sources["torso_height"] = "stature ratio"
    tape: dict[str, float] = {}
    diff: dict[str, float] = {}
    for key, value in (("upper_arm", tape_upper_arm), ("forearm", tape_forearm)):
        t = _number(value)
        if t is None:
            continue
        tape[key] = t
        diff[key] = t - lengths[key]
        if abs(diff[key]) > TAPE_TOLERANCE:
            warnings.append(
                f"{key}: tape {t * 1000:.0f} mm vs landmarks {lengths[key] * 1000:.0f} mm "
                f"(difference {diff[key] * 1000:+.0f} mm > {TAPE_TOLERANCE * 1000:.0f} mm)"
            )
    subject = Subject(
        height=h,
        mass=m,
        name=name,
        upper_arm=lengths["upper_arm"],
        forearm=lengths["forearm"],
        hand=lengths["hand"],
        shoulder_offset=lengths["shoulder_offset"],
    )
    return SubjectFromData(
        subject=subject,
        sources=MappingProxyType(sources),
        tape=MappingProxyType(tape),
        tape_minus_static=MappingProxyType(diff),
        warnings=tuple(warnings),
    )
