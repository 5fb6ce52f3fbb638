"""The person's lengths when only height and mass are known: ratios of stature learned from
the shipped people's static trials, not Winter's table.

:class:`~rhubm_qp.Subject` fills a missing length from Drillis and Contini's stature ratios
(Winter 2009, Fig. 4.1). Those are landmark lengths (the biacromial breadth, acromion to
elbow), while the model's are joint-centre lengths (the glenohumeral centre from the midline,
the GH centre to the elbow centre): on the 8 shipped UE ADL participants (16 arms, lengths from
their static trials by :mod:`rhubm_qp.body.subject_from_data`) the shoulder offset is 0.092 H, not
0.130 H (6.7 cm shorter at 1.80 m), and the upper arm 0.163 H, not 0.186 H. A prediction
tracks the hand path with the model's arm, so these biases bend every posture: leave-one-
participant-out (``benchmarks/predict_lopo.py``, README *Predict*) the 7-arm-joint RMS from
height and mass alone fell from 8.8-11.3 deg (Winter) to about the calibrated model's when the
ratios were learned on the training people only.

:data:`UE_ADL_RATIOS` are the means over the 16 arms (the torso height is not measured by the
static trial, so it stays Winter's 0.288 H); :func:`learned_ratios` computes them from any
subjects (the study fits them inside each training fold; a test recomputes these from the
shipped data). :func:`rhubm_qp.predict` and the evaluation's cold protocols
(:mod:`rhubm_qp.evaluate.protocols`) read them.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np

from rhubm_qp.body.subject import LENGTH_FIELDS, LENGTH_RATIOS

#: Mean length / height of the 8 shipped UE ADL participants' 16 arms (module docstring).
UE_ADL_RATIOS: dict[str, float] = {
    "torso_height": 0.288,
    "shoulder_offset": 0.09216,
    "upper_arm": 0.16269,
    "forearm": 0.14940,
    "hand": 0.05872,
}
#: The ratio tables :func:`rhubm_qp.predict` takes by name.
RATIO_TABLES: dict[str, dict[str, float]] = {"ue_adl": UE_ADL_RATIOS, "winter": LENGTH_RATIOS}


def learned_ratios(subjects: Iterable[Any]) -> dict[str, float]:
    """Mean ``length / height`` per length field over subjects."""
    rows = list(subjects)
    return {f: float(np.mean([getattr(s, f) / s.height for s in rows])) for f in LENGTH_FIELDS}


def ratio_table(ratios: str | dict[str, float]) -> dict[str, float]:
    """A ratio table by name (``"ue_adl"``, ``"winter"``) or as given (checked)."""
    from rhubm_qp.exceptions import InvalidSubjectError

    if isinstance(ratios, str):
        if ratios not in RATIO_TABLES:
            raise InvalidSubjectError("ratios", f"expected one of {sorted(RATIO_TABLES)}")
        return RATIO_TABLES[ratios]
    missing = [f for f in LENGTH_FIELDS if f not in ratios]
    if missing:
        raise InvalidSubjectError("ratios", f"missing {', '.join(missing)}")
    return {f: float(ratios[f]) for f in LENGTH_FIELDS}


__all__ = ["RATIO_TABLES", "UE_ADL_RATIOS", "learned_ratios", "ratio_table"]
