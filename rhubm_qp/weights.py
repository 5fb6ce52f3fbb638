"""Joint weights of the weighted least-norm solution (dissertation section 6.1.2).

Link weights (6.1.2.1) are here; the joint-limit, gradient and combined weights follow in the
same module.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.subject import Subject

Array = NDArray[np.float64]


def link_weights(subject: Subject) -> Array:
    """Static link weights [kg], (10,), in joint order (section 6.1.2.1, eq. 6.11).

    Each joint carries the mass of every segment distal to it, its own segment included
    (Table 3.4 fractions): torso joints W1+W2+W3+W4, shoulder joints W2+W3+W4, elbow flexion and
    pronation W3+W4, wrist joints W4. For 86 kg: 52.35, 4.962, 2.167, 0.559.
    """
    masses = subject.segment_masses
    hand = masses["hand"]
    forearm = masses["forearm"] + hand
    arm = masses["upper_arm"] + forearm
    torso = masses["torso"] + arm
    return np.array([torso] * 3 + [arm] * 3 + [forearm] * 2 + [hand] * 2)
