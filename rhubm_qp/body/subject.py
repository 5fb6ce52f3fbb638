"""A person's body: height, mass, segment lengths and masses.

Lengths not measured come from published anthropometric ratios of stature (Drillis and Contini
1966, as tabulated in Winter, *Biomechanics and Motor Control of Human Movement*, 4th ed.,
2009, Figure 4.1):

==================  ====================================================  =============
length              definition                                            ratio of H
==================  ====================================================  =============
``torso_height``    D1: lumbar base (hip-joint height) to shoulder         0.818 - 0.530
                    centre height
``shoulder_offset`` A1: torso midline to the glenohumeral centre           0.259 / 2
                    (half the biacromial breadth)
``upper_arm``       D2: shoulder centre to elbow centre                    0.186
``forearm``         D3: elbow centre to wrist centre                       0.146
``hand``            D4: wrist centre to palm centre (half the hand length) 0.108 / 2
==================  ====================================================  =============

Segment masses are the dissertation's Table 3.4 fractions of body mass (torso 0.551, upper arm
0.0325, forearm 0.0187, hand 0.0065). Centre-of-mass positions along each segment and radii of
gyration are Winter (2009), Table 4.1: upper arm 0.436 / 0.322, forearm 0.430 / 0.303, hand at
the palm centre / 0.297, trunk-head-neck 0.66 of the torso height / 0.503 (proximal fractions).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.validation import positive_finite
from rhubm_qp.exceptions import InvalidSubjectError

#: Length ratios of stature (Drillis and Contini 1966; Winter 2009, Fig. 4.1).
LENGTH_RATIOS: dict[str, float] = {
    "torso_height": 0.818 - 0.530,
    "shoulder_offset": 0.259 / 2.0,
    "upper_arm": 0.186,
    "forearm": 0.146,
    "hand": 0.108 / 2.0,
}

#: Segment mass fractions of body mass (dissertation Table 3.4).
MASS_FRACTIONS: dict[str, float] = {
    "torso": 0.551,
    "upper_arm": 0.0325,
    "forearm": 0.0187,
    "hand": 0.0065,
}

#: Centre of mass as a fraction of the segment length from its proximal joint (Winter 2009).
COM_FRACTIONS: dict[str, float] = {
    "torso": 0.66,
    "upper_arm": 0.436,
    "forearm": 0.430,
    "hand": 1.0,  # the palm centre, i.e. the end of D4
}

#: Radius of gyration about the centre of mass, fraction of segment length (Winter 2009).
GYRATION_FRACTIONS: dict[str, float] = {
    "torso": 0.503,
    "upper_arm": 0.322,
    "forearm": 0.303,
    "hand": 0.297,
}

LENGTH_FIELDS = tuple(LENGTH_RATIOS)


@dataclass(frozen=True)
class Subject:
    """A person's body measurements.

    Attributes:
        height: Stature [m].
        mass: Body mass [kg].
        torso_height: D1, lumbar base to shoulder-centre height [m].
        shoulder_offset: A1, torso midline to shoulder centre [m].
        upper_arm: D2, shoulder centre to elbow centre [m].
        forearm: D3, elbow centre to wrist centre [m].
        hand: D4, wrist centre to palm centre [m].
        name: Optional identifier (e.g. ``"ADL003"``).
        measured: Names of the lengths that were given rather than estimated from height.
    """

    height: float
    mass: float
    torso_height: float | None = None
    shoulder_offset: float | None = None
    upper_arm: float | None = None
    forearm: float | None = None
    hand: float | None = None
    name: str = ""
    measured: frozenset[str] = field(default=frozenset(), compare=False)

    def __post_init__(self) -> None:
        height = positive_finite(self.height, "height", InvalidSubjectError)
        mass = positive_finite(self.mass, "mass", InvalidSubjectError)
        if not 0.5 <= height <= 2.6:
            raise InvalidSubjectError(
                "height", f"expected metres in 0.5..2.6, got {height!r} (centimetres?)"
            )
        if not 5.0 <= mass <= 400.0:
            raise InvalidSubjectError("mass", f"expected kilograms in 5..400, got {mass!r}")
        object.__setattr__(self, "height", height)
        object.__setattr__(self, "mass", mass)
        measured = set(self.measured)
        for name in LENGTH_FIELDS:
            value = getattr(self, name)
            if value is None:
                value = LENGTH_RATIOS[name] * height
            else:
                value = positive_finite(value, name, InvalidSubjectError)
                measured.add(name)
                if value > 0.6 * height:
                    raise InvalidSubjectError(
                        name, f"{value!r} m is longer than 0.6 x height; lengths are metres"
                    )
            object.__setattr__(self, name, value)
        object.__setattr__(self, "measured", frozenset(measured))
        arm = self.upper_arm + self.forearm  # type: ignore[operator]
        if self.hand >= arm:  # type: ignore[operator]
            raise InvalidSubjectError(
                "hand", f"{self.hand:.3f} m is not shorter than the arm ({arm:.3f} m)"
            )

    @property
    def lengths(self) -> dict[str, float]:
        """The five model lengths [m] by field name."""
        return {name: float(getattr(self, name)) for name in LENGTH_FIELDS}

    @property
    def segment_masses(self) -> dict[str, float]:
        """Segment masses [kg] (Table 3.4): torso, upper_arm, forearm, hand."""
        return {seg: frac * self.mass for seg, frac in MASS_FRACTIONS.items()}

    def replace(self, **changes: Any) -> Subject:
        """A copy with some fields changed (lengths not changed keep their values)."""
        values: dict[str, Any] = {
            "height": self.height,
            "mass": self.mass,
            "name": self.name,
            **{n: getattr(self, n) for n in LENGTH_FIELDS},
        }
        values.update(changes)
        measured = set(self.measured) | {n for n in changes if n in LENGTH_FIELDS}
        values["measured"] = frozenset(measured)
        return Subject(**values)

    @classmethod
    def from_adlinfo(cls, path: str | Path, participant: str, side: str = "R") -> Subject:
        """Read a participant's row of the UE ADL database's ``ADLinfo.xlsx``.

        Uses ``Height`` [m], ``Weight`` [kg] and the upper- and lower-arm tape lengths
        ``RUA``/``RLA`` (or ``LUA``/``LLA`` for ``side="L"``) [mm]. The other lengths come from
        the height ratios.

        Raises:
            InvalidSubjectError: The participant is absent or a needed cell is empty/invalid
                (the field names the column).
        """
        from rhubm_qp.body.adlinfo import read_adlinfo_row

        row = read_adlinfo_row(path, participant)
        side = side.upper()
        if side not in ("R", "L"):
            raise InvalidSubjectError("side", f"expected 'R' or 'L', got {side!r}")

        def cell(column: str) -> float:
            value = row.get(column)
            if value is None or (isinstance(value, float) and math.isnan(value)):
                raise InvalidSubjectError(
                    column, f"empty for participant {participant} in {Path(path).name}"
                )
            return positive_finite(value, column, InvalidSubjectError)

        upper = cell(f"{side}UA") / 1000.0
        lower = cell(f"{side}LA") / 1000.0
        return cls(
            height=cell("Height"),
            mass=cell("Weight"),
            upper_arm=upper,
            forearm=lower,
            name=participant,
        )


def link_weights(subject: Subject) -> NDArray[np.float64]:
    """Static link weights [kg], (10,), in joint order (section 6.1.2.1, eq. 6.11).

    Each joint carries the mass of every segment distal to it, its own segment included
    (Table 3.4 fractions): torso joints W1+W2+W3+W4, shoulder joints W2+W3+W4, elbow flexion and
    pronation W3+W4, wrist joints W4. For 86 kg: 52.35, 4.962, 2.167, 0.559. (Also
    ``rhubm_qp.link_weights`` and ``rhubm_qp.criteria.weights.link_weights``.)
    """
    masses = subject.segment_masses
    hand = masses["hand"]
    forearm = masses["forearm"] + hand
    arm = masses["upper_arm"] + forearm
    torso = masses["torso"] + arm
    return np.array([torso] * 3 + [arm] * 3 + [forearm] * 2 + [hand] * 2)
