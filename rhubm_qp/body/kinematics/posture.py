"""The chain at one posture with preallocated buffers: ``model.single_kinematics()`` (see
:mod:`rhubm_qp.body.kinematics`)."""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.joints import NUM_JOINTS
from rhubm_qp.body.kinematics.hessian import LEVI_CIVITA_9, ChainHessian, chain_hessian
from rhubm_qp.body.kinematics.kernels import CHAIN
from rhubm_qp.exceptions import TaskDefinitionError

Array = NDArray[np.float64]


_FLOAT64 = np.dtype(np.float64)


def _bytes(q: Any) -> bytes:
    """``q`` as float64 bytes (no conversion for a float64 array, the usual case)."""
    if q.__class__ is np.ndarray and q.dtype is _FLOAT64:
        return q.tobytes()
    return np.asarray(q, dtype=float).tobytes()


class PostureKinematics:
    """The chain at one posture, every buffer preallocated: ``model.single_kinematics()``.

    The one per-posture kinematics record: what the criteria (``value_at``, ``gradient_at``),
    the weights (:class:`~rhubm_qp.criteria.weights.CombinedWeights`) and the QP tasks and limits
    (:mod:`rhubm_qp.tasks`, :mod:`rhubm_qp.limits`) read. Call it with a posture; it returns
    the hand pose and Jacobian and keeps what they reuse::

        kinematics = model.single_kinematics()
        hand, jacobian = kinematics(q)      # (4, 4) [m], (6, 10): new arrays every call
        kinematics.q, kinematics.model      # the posture held [rad] (read-only), its model
        kinematics.hand                     # (4, 4) hand (palm-centre) pose, base frame [m]
        kinematics.frames                   # (11, 4, 4) DH frames 0..10, base frame [m]
        kinematics.axes, kinematics.origins # (10, 3) signed joint axes, points on them [m]
        kinematics.point(6)                 # (3,) a point fixed to DH frame 6 (the elbow) [m]
        kinematics.point_jacobian(6)        # (3, 10) its linear Jacobian [m/rad]
        kinematics.hessian("linear")        # d Jv / d q (ChainHessian, on first use)

    The same numbers as ``model.hand_pose(q)``, ``model.jacobian(q)``, ``model.joint_axes(q)``
    and ``dh_frames(model.geometry, q[None])[0]`` (the same operations: the tests hold them
    to 1e-14),
    without input validation: ``q`` must be a finite float (10,) array [rad]. ``frames`` and
    ``origins`` are buffers that the next call overwrites; ``hand``, ``jacobian`` and the
    Hessians are new arrays every call (``axes`` is a view of the Jacobian's angular rows). One
    object serves one loop (it is not thread-safe). :meth:`at` makes sure it holds a posture,
    computing only if the last call had another: the tracker computes the kinematics once per
    iteration, and the step methods and weights it calls reuse them through ``at(q)``.

    Attributes:
        jacobian: Hand Jacobian (6, 10) (NaN before the first call).
    """

    def __init__(self, model: Any) -> None:
        # the UpperBodyModel that made it (model.single_kinematics()); typed Any: the model
        # is the layer above the kinematics, which import nothing of it
        self.model: Any = model
        geometry = model.geometry
        self._offset = np.array(geometry.offset, dtype=float)
        self._sign = np.array(geometry.sign, dtype=float)
        # link_i = template_i + cos(theta_i) C_i + sin(theta_i) S_i: C_i, S_i hold the
        # coefficients of the rotation entries (the template is 0 there), so the sum is exact.
        self._template = np.array(geometry.link_template, dtype=float).reshape(NUM_JOINTS, 1, 16)
        trig = np.zeros((NUM_JOINTS, 2, 4, 4))
        ca, sa = geometry.cos_alpha, geometry.sin_alpha
        trig[:, 0, 0, 0], trig[:, 1, 0, 1] = 1.0, -1.0
        trig[:, 1, 1, 0], trig[:, 0, 1, 1] = ca, ca
        trig[:, 1, 2, 0], trig[:, 0, 2, 1] = sa, sa
        self._trig_coefficients = trig.reshape(NUM_JOINTS, 2, 16)
        self._template_rows = self._template.reshape(NUM_JOINTS, 16)
        self._cos_sin = np.empty((NUM_JOINTS, 1, 2))
        self._link = np.empty((NUM_JOINTS, 1, 16))
        self._links = [self._link[i].reshape(4, 4) for i in range(NUM_JOINTS)]
        self._frames = np.empty((NUM_JOINTS + 1, 4, 4))
        self._frames[0] = geometry.transform_base_to_dh0
        self._frame_views = [self._frames[i] for i in range(NUM_JOINTS + 1)]
        self._tool = np.array(geometry.transform_10_to_hand, dtype=float)
        # views (3, 10): unsigned z axes and origins of DH frames 1..10, by component
        self._z_rows = self._frames[1:, :3, 2].T
        self._origin_rows = self._frames[1:, :3, 3].T
        self._origins = self._frames[1:, :3, 3]
        self._lever_rows = np.empty((3, NUM_JOINTS))
        self._outer = np.empty((3, 3, NUM_JOINTS))
        self._theta = np.empty(NUM_JOINTS)
        self._key = np.full(NUM_JOINTS, np.nan).tobytes()  # q of the last call, as bytes
        self._hand: Array = np.full((4, 4), np.nan)
        self.jacobian: Array = np.full((6, NUM_JOINTS), np.nan)
        self._hessians: dict[str, ChainHessian] = {}
        self._stale = False  # frames and hand pose not computed for the posture held
        self._q: Array | None = None  # the posture held, as a read-only array (on first read)
        # the compiled chain (numba imported here, at the first record, not at import)
        self._chain: Any = None if CHAIN is None else CHAIN.dispatcher

    def __call__(self, q: Array) -> tuple[Array, Array]:
        """Hand pose (4, 4) and Jacobian (6, 10) at ``q`` (float (10,) [rad]), new arrays.

        With numba (the ``fast`` extra) one compiled pass
        (:func:`rhubm_qp.body.kinematics.kernels.chain`, the same numbers to rounding), else
        the numpy code below."""
        self._key = q.tobytes()
        chain = self._chain
        if chain is not None:
            hand = np.empty((4, 4))
            jac = np.empty((6, NUM_JOINTS))
            chain(
                q,
                self._sign,
                self._offset,
                self._trig_coefficients,
                self._template_rows,
                self._tool,
                self._frames,
                hand,
                jac,
            )
            self._hand, self.jacobian = hand, jac
            self._hessians = {}
            self._stale = False
            self._q = None
            return hand, jac
        return self._numpy_chain(q)

    def _numpy_chain(self, q: Array) -> tuple[Array, Array]:
        """:meth:`__call__` in numpy (without numba; the tests compare the two)."""
        self._key = q.tobytes()
        th = np.multiply(self._sign, q, out=self._theta)
        th += self._offset
        np.cos(th, out=self._cos_sin[:, 0, 0])
        np.sin(th, out=self._cos_sin[:, 0, 1])
        link = np.matmul(self._cos_sin, self._trig_coefficients, out=self._link)
        link += self._template
        f, lk = self._frame_views, self._links
        for i in range(NUM_JOINTS):  # a loop over joints: the chain product
            np.dot(f[i], lk[i], out=f[i + 1])
        hand = f[NUM_JOINTS] @ self._tool
        jac = np.empty((6, NUM_JOINTS))
        axes = np.multiply(self._z_rows, self._sign, out=jac[3:])  # z_i, by component
        lever = np.subtract(hand[:3, 3:], self._origin_rows, out=self._lever_rows)  # p - o_i
        outer = np.multiply(axes[:, None, :], lever[None, :, :], out=self._outer)
        np.matmul(LEVI_CIVITA_9, outer.reshape(9, NUM_JOINTS), out=jac[:3])  # z_i x (p - o_i)
        self._hand, self.jacobian = hand, jac
        self._hessians = {}
        self._stale = False
        self._q = None
        return hand, jac

    def adopt(self, q: Array, jacobian: Array) -> PostureKinematics:
        """Hold posture ``q`` with its hand Jacobian computed elsewhere, skipping the chain
        product until the frames or the hand pose are read.

        For a caller that has the Jacobian anyway, from MuJoCo's ``mj_jacSite`` on
        ``model.mjcf()`` (the same chain, equal to rounding): the QP step. The criteria that
        need only the Jacobian (all but the gravity load) then cost no forward kinematics.
        """
        self._key = _bytes(q)
        self.jacobian = jacobian
        self._hessians = {}
        self._stale = True
        self._q = None
        return self

    @property
    def frames(self) -> Array:
        """DH frames 0..10 in the base frame (11, 4, 4) (a buffer)."""
        if self._stale:
            self(self.q)
        return self._frames

    @property
    def origins(self) -> Array:
        """A point on each joint axis (the DH frame origins) [m], (10, 3) (a buffer view)."""
        if self._stale:
            self(self.q)
        return self._origins

    @property
    def hand(self) -> Array:
        """Hand (palm-centre) pose in the base frame (4, 4) (NaN before the first call)."""
        if self._stale:
            self(self.q)
        return self._hand

    @property
    def q(self) -> Array:
        """The posture held [rad] (10,), read-only (NaN before the first call)."""
        q = self._q
        if q is None:
            q = self._q = np.frombuffer(self._key)  # float64, read-only: a view of the bytes
        return q

    @property
    def key(self) -> bytes:
        """The posture held as bytes (``q.tobytes()``): a new object whenever the record moves
        to another posture, the same while it holds this one (what caches key on)."""
        return self._key

    def point(self, frame: int, offset: Array | None = None) -> Array:
        """Position [m] (3,) of the point fixed to DH frame ``frame`` (0..10) at ``offset``
        (its coordinates in that frame [m], (3,); default the frame's origin), base frame.

        The joint centres: ``point(rhubm_qp.body.joints.LANDMARK_FRAME["elbow"])`` and so on.
        """
        pose = self.frames[frame]
        if offset is None:
            return pose[:3, 3].copy()
        return pose[:3, :3] @ np.asarray(offset, dtype=float) + pose[:3, 3]

    def point_jacobian(self, frame: int, offset: Array | None = None) -> Array:
        """Linear Jacobian [m/rad] (3, 10) of the point of :meth:`point`: column ``j`` is
        ``z_j x (p - o_j)`` for the joints that move the frame (``j < frame``), else 0."""
        p = self.point(frame, offset)
        jac = np.zeros((3, NUM_JOINTS))
        if frame > 0:
            axes = self.axes[:frame]
            lever = p - self.origins[:frame]
            jac[:, :frame] = np.cross(axes, lever).T
        return jac

    @property
    def axes(self) -> Array:
        """Joint axes (10, 3) of the last call: unit, positive direction, base frame (a view
        of :attr:`jacobian`)."""
        return self.jacobian[3:].T

    def hessian(self, part: Literal["linear", "angular"]) -> ChainHessian:
        """The kinematic Hessian of the Jacobian's linear or angular block at the last posture
        (:func:`chain_hessian`; computed on first use, kept until the next call)."""
        hessian = self._hessians.get(part)
        if hessian is None:
            axes = self.axes
            if part == "linear":
                hessian = chain_hessian(axes, self.jacobian[:3].T)
            else:
                hessian = chain_hessian(axes, axes, strict=True)
            self._hessians[part] = hessian
        return hessian

    def at(self, q: Any) -> PostureKinematics:
        """This object holding the kinematics at ``q``: computed unless the last call had
        exactly ``q`` (compared bit for bit)."""
        if _bytes(q) != self._key:
            self(np.asarray(q, dtype=float))
        return self

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        # Rebuilt from the model: pickling would turn the buffer views into separate copies.
        return (type(self), (self.model,))

    def __repr__(self) -> str:
        return f"PostureKinematics(q={np.array2string(self.q, precision=3)})"


def configuration_kinematics(
    owner: Any, cached: PostureKinematics | None, configuration: Any
) -> PostureKinematics:
    """The kinematics at a :class:`mink.Configuration`'s ``q`` for a task or limit ``owner``
    used by :func:`mink.solve_ik` (``owner.model`` must be set; ``cached``: its record from a
    previous call, or None). The same chain as MuJoCo's ``model.mjcf()``, equal to rounding.

    Raises:
        TaskDefinitionError: The owner was built without a model.
    """
    model = owner.model
    if model is None:
        raise TaskDefinitionError(
            f"{type(owner).__name__}: build it with model=... to use it with mink.solve_ik"
        )
    kinematics = cached if cached is not None else model.single_kinematics()
    return kinematics.at(np.array(configuration.q, dtype=float))
