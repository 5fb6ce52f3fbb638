"""The chain's constant geometry: one frozen record that the kinematics, the segment inertials
and the MJCF read (built from a :class:`~rhubm_qp.body.subject.Subject` by the model).

The chain is RHUBM's (dissertation Table 3.5) in modified (Craig) Denavit-Hartenberg form,
``T_{i-1,i} = RotX(alpha_{i-1}) TransX(a_{i-1}) RotZ(theta_i) TransZ(d_i)`` with
``theta_i = offset_i + sign_i q_i``; why these offsets and signs, the base frame and the hand
offset are what they are is in the docstring of :mod:`rhubm_qp.body.model`. Here are the numbers:

* the DH parameters ``alpha``, ``a``, ``d``, ``offset``, ``sign`` (10,) and the hand length D4;
* ``transform_base_to_dh0`` (DH frame 0 in the ISB base frame) and ``transform_10_to_hand``
  (the palm-centre frame in DH frame 10: base-aligned at ``q = 0``, D4 along the forearm);
* what the kinematics precompute from them: ``link_fixed`` (``RotX(alpha) TransX(a)`` per
  link), ``link_template`` (the constant entries of a whole link), ``cos_alpha``, ``sin_alpha``;
* ``neutral_frames``: the DH frames 0..10 at ``q = 0`` (11, 4, 4) [m], from which the segments'
  anatomical frames and the inertials are measured.

Every array is read-only. :func:`chain_frames` is the forward kinematics of a few postures at a
time (all links built at once, then ten small products); :mod:`rhubm_qp.body.kinematics` holds the
batched and single-posture paths on the same record.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.joints import NUM_JOINTS

if TYPE_CHECKING:
    from rhubm_qp.body.subject import Subject

Array = NDArray[np.float64]

__all__ = [
    "DH_ALPHA_DEG",
    "DH_OFFSET_DEG",
    "DH_SIGN",
    "ROTATION_BASE_TO_DH0",
    "ChainGeometry",
    "chain_frames",
]

#: Table 3.5 twist angles alpha_{i-1} [deg].
DH_ALPHA_DEG = np.array([0.0, 90.0, -90.0, 0.0, -90.0, -90.0, -90.0, -90.0, -90.0, -90.0])
#: theta offsets [deg] making q = 0 the anatomical posture (Table 3.5 prints 90, 90, -90, 0,
#: -90, 0, 180, 90, 90, 180; see the docstring of :mod:`rhubm_qp.body.model`).
DH_OFFSET_DEG = np.array([0.0, -90.0, 90.0, 0.0, 0.0, 90.0, 180.0, 0.0, 90.0, 0.0])
#: Joint signs: theta_i = offset_i + sign_i q_i.
DH_SIGN = np.array([1.0, 1.0, 1.0, 1.0, -1.0, -1.0, -1.0, -1.0, 1.0, -1.0])
#: DH frame 0 in the ISB base frame (columns x0, y0, z0): z0 forward.
ROTATION_BASE_TO_DH0 = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
for _constant in (DH_ALPHA_DEG, DH_OFFSET_DEG, DH_SIGN, ROTATION_BASE_TO_DH0):
    _constant.setflags(write=False)


def _frozen(values: Array) -> Array:
    out = np.array(values, dtype=float)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class ChainGeometry:
    """The constant geometry of the chain (see the module docstring); arrays read-only.

    Attributes:
        alpha: Twist angles alpha_{i-1} [rad] (10,).
        a: Link lengths a_{i-1} [m] (10,) (A1 the shoulder offset, at index 3).
        d: Link offsets d_i [m] (10,) (D1 torso height, D2 upper arm, D3 forearm at 3, 5, 7).
        offset: theta offsets [rad] (10,).
        sign: Joint signs (10,): ``theta_i = offset_i + sign_i q_i``.
        hand_length: D4, wrist centre to palm centre [m].
        transform_base_to_dh0: DH frame 0 in the base frame (4, 4).

    Derived (not arguments): ``link_fixed`` (10, 4, 4), ``link_template`` (10, 4, 4),
    ``cos_alpha``, ``sin_alpha`` (10,), ``neutral_frames`` (11, 4, 4) and
    ``transform_10_to_hand`` (4, 4).
    """

    alpha: Array
    a: Array
    d: Array
    offset: Array
    sign: Array
    hand_length: float
    transform_base_to_dh0: Array
    link_fixed: Array = field(init=False, repr=False)
    link_template: Array = field(init=False, repr=False)
    cos_alpha: Array = field(init=False, repr=False)
    sin_alpha: Array = field(init=False, repr=False)
    neutral_frames: Array = field(init=False, repr=False)
    transform_10_to_hand: Array = field(init=False, repr=False)

    def __post_init__(self) -> None:
        def set_(name: str, value: Array) -> None:
            object.__setattr__(self, name, _frozen(value))

        for name in ("alpha", "a", "d", "offset", "sign"):
            set_(name, np.asarray(getattr(self, name), dtype=float).reshape(NUM_JOINTS))
        set_("transform_base_to_dh0", np.asarray(self.transform_base_to_dh0, float).reshape(4, 4))
        object.__setattr__(self, "hand_length", float(self.hand_length))
        alpha, a, d = self.alpha, self.a, self.d
        fixed = np.zeros((NUM_JOINTS, 4, 4))  # RotX(alpha_{i-1}) TransX(a_{i-1})
        for i in range(NUM_JOINTS):
            ci, si = np.cos(alpha[i]), np.sin(alpha[i])
            fixed[i, :3, :3] = ((1.0, 0.0, 0.0), (0.0, ci, -si), (0.0, si, ci))
            fixed[i, 0, 3] = a[i]
            fixed[i, 3, 3] = 1.0
        set_("link_fixed", fixed)
        c, s = np.cos(alpha), np.sin(alpha)
        set_("cos_alpha", c)
        set_("sin_alpha", s)
        # constant entries of RotX(alpha) TransX(a) RotZ(theta) TransZ(d)
        template = np.zeros((NUM_JOINTS, 4, 4))
        template[:, 0, 3] = a
        template[:, 1, 2] = -s
        template[:, 1, 3] = -s * d
        template[:, 2, 2] = c
        template[:, 2, 3] = c * d
        template[:, 3, 3] = 1.0
        set_("link_template", template)
        neutral = chain_frames(self, np.zeros((1, NUM_JOINTS)))[0]
        set_("neutral_frames", neutral)
        # The hand (palm-centre) frame in DH frame 10: base-aligned at q = 0, D4 distally.
        rotation_10 = neutral[10, :3, :3]
        tool = np.eye(4)
        tool[:3, :3] = rotation_10.T
        tool[:3, 3] = rotation_10.T @ np.array([0.0, -self.hand_length, 0.0])
        set_("transform_10_to_hand", tool)

    @classmethod
    def from_subject(cls, subject: Subject) -> ChainGeometry:
        """RHUBM's geometry for a person: Table 3.5 angles, the subject's lengths [m]."""
        lengths = subject.lengths
        a = np.zeros(NUM_JOINTS)
        d = np.zeros(NUM_JOINTS)
        a[3] = lengths["shoulder_offset"]  # A1
        d[3] = lengths["torso_height"]  # D1
        d[5] = lengths["upper_arm"]  # D2
        d[7] = lengths["forearm"]  # D3
        base = np.eye(4)
        base[:3, :3] = ROTATION_BASE_TO_DH0
        return cls(
            alpha=np.deg2rad(DH_ALPHA_DEG),
            a=a,
            d=d,
            offset=np.deg2rad(DH_OFFSET_DEG),
            sign=DH_SIGN,
            hand_length=lengths["hand"],  # D4
            transform_base_to_dh0=base,
        )


def chain_frames(geometry: ChainGeometry, q: Array) -> Array:
    """Base-frame poses of DH frames 0..10, (N, 11, 4, 4), for a few validated postures
    (N, 10): all N x 10 link matrices built at once, then ten small products (faster than the
    column updates of :func:`rhubm_qp.body.kinematics.dh_frames` below about 16 postures)."""
    n = q.shape[0]
    theta = geometry.offset + geometry.sign * q
    link = np.empty((n, NUM_JOINTS, 4, 4))
    link[:] = geometry.link_template
    ct, st = np.cos(theta), np.sin(theta)
    link[..., 0, 0] = ct
    link[..., 0, 1] = -st
    link[..., 1, 0] = st * geometry.cos_alpha
    link[..., 1, 1] = ct * geometry.cos_alpha
    link[..., 2, 0] = st * geometry.sin_alpha
    link[..., 2, 1] = ct * geometry.sin_alpha
    frames = np.empty((n, NUM_JOINTS + 1, 4, 4))
    frames[:, 0] = geometry.transform_base_to_dh0
    for i in range(NUM_JOINTS):  # a loop over joints, not postures
        np.matmul(frames[:, i], link[:, i], out=frames[:, i + 1])
    return frames
