"""The posture prior's prediction for the trajectory point being tracked, shared by the prior
tasks of one method and computed once per point."""

from __future__ import annotations

import weakref
from typing import TYPE_CHECKING, Any

import numpy as np

from rhubm_qp.body.joints import LANDMARK_FRAME
from rhubm_qp.exceptions import TaskDefinitionError
from rhubm_qp.tasks.posture_task import wrap

if TYPE_CHECKING:
    from rhubm_qp.body.kinematics import PostureKinematics
    from rhubm_qp.criteria.step_state import StepState
    from rhubm_qp.prior import ModelPrior, PosturePrior

Array = np.ndarray

_SHOULDER, _ELBOW = LANDMARK_FRAME["shoulder"], LANDMARK_FRAME["elbow"]


class FramePrior:
    """A :class:`~rhubm_qp.prior.PosturePrior` queried at each trajectory point's target.

    In a tracker's step (``state.frame_target`` set) the prior sees the point's *target* hand
    pose and the point's start posture ``state.frame_start``: both fixed over the point's
    iterations, so the targets built from them do not depend on the iteration count. Outside a
    tracker it sees the current hand pose and posture. The prediction is kept for the last
    point (one per model), so the tasks sharing this object pay for one prediction per point;
    when the state carries the whole trajectory (``state.targets``), the prior predicts every
    point at once at the first (vectorised: about 2 us per point instead of 35).

    **The start offset.** Along a trajectory, the prediction carries ``k`` times the
    residual of the trajectory's start posture ``q_0`` (``state.frame_start`` at point 0) from
    the prior's posture for the first target: ``q*_k + k wrap(q_0 - q*_0)``, and the scaled
    elbow offset likewise, ``e*_k + k ((E_0 - S_0) / L - e*_0)`` (``E_0``, ``S_0`` the elbow
    and shoulder centres at ``q_0``). The start posture is what the tracker is given; its
    residual is the person's own style where the prior's typical one misses it (the swivel of
    an elbow carried further out, a pronation held), and it persists along the movement: on
    leave-one-participant-out of the shipped data (issue 28) the largest single gain of the
    prior's research (``docs/prior.md``). The residual is formed at the first point of a
    trajectory the prior is asked about (the tracker takes no step at point 0, whose hand is
    the start's: point 1, started from ``q_0``), against the prior's prediction for the
    previous point's target (the one that start posture holds), and kept for the trajectory
    (a new one: another ``state.targets`` or model, or a point before the last seen; a restart
    of a point from another seed does not form it again). Outside a tracker (no
    ``state.frame_target``) there is no start, and no offset.

    Args:
        prior: The trained prior.
        start_offset: ``k`` in [0, 1] (0: the prior's prediction as it is).
    """

    def __init__(self, prior: PosturePrior, start_offset: float = 0.0) -> None:
        if not hasattr(prior, "for_model"):
            raise TaskDefinitionError(f"FramePrior: expected a PosturePrior, got {prior!r}")
        k = start_offset
        if isinstance(k, bool) or not (isinstance(k, int | float) and 0.0 <= k <= 1.0):
            raise TaskDefinitionError(f"FramePrior start_offset: expected in [0, 1], got {k!r}")
        self.start_offset = float(k)
        self.prior = prior
        self._bound: weakref.WeakKeyDictionary[Any, ModelPrior] = weakref.WeakKeyDictionary()
        self._key: tuple[Any, ...] | None = None
        self._value: tuple[Array, Array, Array, Array] | None = None
        self._kinematics: Any = None
        self._seen: tuple[Any, ...] = ()
        self._seen_start: Any = None
        self._batch_for: tuple[int, int] | None = None
        self._batch_value: tuple[Array, Array] | None = None
        self._batch_targets: Any = None
        self._offset: tuple[Array, Array] | None = None  # (q residual, scaled elbow residual)
        self._offset_for: tuple[int, Any] | None = None  # (id(model), the trajectory's targets)
        self._last_frame = -1
        self._carried: tuple[Any, Any, tuple[Array, Array]] | None = None  # carried_batch's

    def start(self, kinematics: PostureKinematics, state: StepState | None) -> Array:
        """The posture [rad] (10,) the point started from (the current one outside a tracker)."""
        if state is not None and state.frame_start is not None:
            return np.asarray(state.frame_start, dtype=float)
        return kinematics.q

    def at(
        self, kinematics: PostureKinematics, state: StepState | None
    ) -> tuple[Array, Array, Array, Array]:
        """``(q* [rad] (10,), elbow* [m] (3,), shoulder, elbow [m] (3,) at the start posture)``:
        the prior's posture and elbow centre (its scaled elbow offset placed at the start
        posture's shoulder) for the point."""
        model = kinematics.model
        if state is not None and state.frame_target is not None:
            seen = (id(model), state.frame, id(state.frame_target))
            if self._value is not None and self._seen == seen:
                if self._seen_start is state.frame_start:
                    return self._value  # the point's next iteration, or the other prior task
            q0 = self.start(kinematics, state)
            batch = self._batch(model, state)
            if batch is not None:
                q_star, elbow_scaled = batch[0][state.frame], batch[1][state.frame]
            else:
                q_star, elbow_scaled = self._predict(model, state.frame_target, state)
            value = self._place(kinematics, model, q0, q_star, elbow_scaled)
            if self.start_offset > 0.0:
                value = self._carry(model, state, q0, value, elbow_scaled)
            self._seen, self._seen_start, self._key = seen, state.frame_start, None
            self._value = value
            return value
        # outside a tracker: the current hand pose and posture, kept while they are the same
        q0 = kinematics.q
        hand = kinematics.hand
        key = (id(model), np.asarray(hand, dtype=float).tobytes(), q0.tobytes())
        if key == self._key and self._value is not None:
            return self._value
        q_star, elbow_scaled = self._predict(model, hand, state)
        value = self._place(kinematics, model, q0, q_star, elbow_scaled)
        self._key, self._value, self._seen = key, value, ()
        return value

    def _predict(self, model: Any, hand: Array, state: StepState | None) -> tuple[Array, Array]:
        bound = self._bound.get(model)
        if bound is None:
            bound = self._bound[model] = self.prior.for_model(model)
        task = None if state is None or self.prior.features.w_task <= 0 else state.task
        return bound.predict_one(np.ascontiguousarray(hand, dtype=float), task=task)

    def _place(
        self, kinematics: Any, model: Any, q0: Array, q_star: Array, elbow_scaled: Array
    ) -> tuple[Array, Array, Array, Array]:
        """The prediction with the elbow placed at the start posture's shoulder."""
        if kinematics.key == q0.tobytes():
            kin = kinematics  # the point's first step is taken at its start posture
        else:
            kin = self._kinematics
            if kin is None or kin.model is not model:
                kin = self._kinematics = model.single_kinematics()
            kin.at(q0)
        shoulder, elbow = kin.point(_SHOULDER), kin.point(_ELBOW)
        arm = self._arm(model)
        return (np.array(q_star), shoulder + arm * np.asarray(elbow_scaled), shoulder, elbow)

    def _carry(
        self,
        model: Any,
        state: StepState,
        q0: Array,
        value: tuple[Array, Array, Array, Array],
        elbow_scaled: Array,
    ) -> tuple[Array, Array, Array, Array]:
        """The point's prediction ``value`` (:meth:`_place`'s, at its start posture ``q0``)
        with the start offset (class docstring); ``elbow_scaled`` the prior's scaled elbow
        offset of the point."""
        q_star, _, shoulder, elbow = value
        arm = self._arm(model)
        k = self.start_offset
        dq, de = self._offset_now(model, state, q0, q_star, elbow_scaled, shoulder, elbow)
        return (q_star + k * dq, shoulder + arm * (elbow_scaled + k * de), shoulder, elbow)

    def _offset_now(
        self,
        model: Any,
        state: StepState,
        q0: Array,
        q_star: Array,
        elbow_scaled: Array,
        shoulder: Array,
        elbow: Array,
    ) -> tuple[Array, Array]:
        """The trajectory's start residual ``(wrap(q_0 - q*), (E_0 - S_0) / L - e*)``, formed
        at the first point asked about (class docstring) and kept: ``q_star``,
        ``elbow_scaled`` the point's prediction, ``shoulder``, ``elbow`` the centres at its start
        posture ``q0``."""
        arm = self._arm(model)
        frame, last = state.frame, self._last_frame
        self._last_frame = frame
        held = self._offset_for
        if held is None or held[0] != id(model) or held[1] is not state.targets or frame < last:
            # the trajectory's first point asked about: its start posture against the prior's
            # prediction for the previous point's target (the one that posture reached)
            q_ref, e_ref = q_star, elbow_scaled
            if frame > 0 and state.targets is not None:
                batch = self._batch(model, state)
                if batch is not None:
                    q_ref, e_ref = batch[0][frame - 1], batch[1][frame - 1]
                else:
                    q_ref, e_ref = self._predict(model, state.targets[frame - 1], state)
            self._offset = (wrap(q0 - q_ref), (elbow - shoulder) / arm - e_ref)
            self._offset_for = (id(model), state.targets)  # kept alive: the id stays its own
        assert self._offset is not None
        return self._offset

    def carried_batch(
        self, model: Any, state: StepState, q0: Array, start_frames: Array
    ) -> tuple[Array, Array] | None:
        """The predictions for every target of the trajectory with the start offset carried
        (``q* + k dq``, ``e* + k de``), for the point ``state.frame`` started at ``q0`` (its
        DH frames ``start_frames``, (11, 4, 4)): what :meth:`at` gives point by point (the
        same operations, so the same bits), for a step that forms its targets itself
        (:mod:`rhubm_qp.ik.fast_step`). Computed again only when the offset is formed again
        (a new trajectory, or a point before the last). None without the trajectory's
        predictions (:meth:`_batch`)."""
        kept, held, frame = self._carried, self._offset_for, state.frame
        if (
            kept is not None
            and held is not None
            and held[1] is state.targets
            and held[0] == id(model)
            and frame >= self._last_frame
            and kept[0] is self._offset
        ):  # this trajectory's, formed already: what _offset_now would keep
            self._last_frame = frame
            return kept[2]
        batch = self._batch(model, state)
        if batch is None:
            return None
        shoulder = start_frames[_SHOULDER, :3, 3].copy()
        elbow = start_frames[_ELBOW, :3, 3].copy()
        offset = self._offset_now(
            model, state, q0, batch[0][frame], batch[1][frame], shoulder, elbow
        )
        k = self.start_offset
        carried = (batch[0] + k * offset[0], batch[1] + k * offset[1])
        self._carried = (offset, batch, carried)
        return carried

    def prepare(self, model: Any, state: StepState) -> None:
        """The predictions for every target of the state's trajectory (``state.targets``),
        computed now (a tracker calls it before the first point, :meth:`rhubm_qp.ik.QPMethod.
        prepare_track`) rather than in the first point's step: the same arrays, kept for the
        steps."""
        self._batch(model, state)

    def _batch(self, model: Any, state: Any) -> tuple[Array, Array] | None:
        """The prior's predictions for every target of the state's trajectory, computed once
        per trajectory (None without one, or a prior with a phase feature)."""
        targets = state.targets
        if targets is None or self.prior.features.w_phase > 0:
            return None
        if (
            targets is self._batch_targets
            and self._batch_for == (id(model), id(targets))
            and self._batch_value is not None
        ):
            return self._batch_value
        features = self.prior.features
        task = state.task if features.w_task > 0 else None
        bound = self._bound.get(model)
        if bound is None:
            bound = self._bound[model] = self.prior.for_model(model)
        prediction = bound.predict(np.asarray(targets, dtype=float), task=task)
        self._batch_value = (prediction.q, prediction.elbow)
        self._batch_for = (id(model), id(targets))
        self._batch_targets = targets  # kept alive: the id stays this trajectory's
        return self._batch_value

    @staticmethod
    def _arm(model: Any) -> float:
        """The arm length D2 + D3 [m] of a model."""
        subject: Any = model.subject
        return float(subject.upper_arm + subject.forearm)

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_bound"] = None
        state["_key"] = state["_value"] = state["_kinematics"] = state["_seen_start"] = None
        state["_seen"] = ()
        state["_batch_for"] = state["_batch_value"] = state["_batch_targets"] = None
        state["_offset"] = state["_offset_for"] = state["_carried"] = None
        state["_last_frame"] = -1
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._bound = weakref.WeakKeyDictionary()

    def __repr__(self) -> str:
        return (
            f"FramePrior(participants={list(self.prior.participants)}, "
            f"start_offset={self.start_offset})"
        )


def as_frame_prior(prior: Any) -> FramePrior:
    """A :class:`FramePrior` from one, a :class:`~rhubm_qp.prior.PosturePrior` or a prior file
    (these without a start offset: pass a FramePrior to have one)."""
    if isinstance(prior, FramePrior):
        return prior
    if prior is None:
        raise TaskDefinitionError("a posture prior is required (a PosturePrior or its file)")
    if isinstance(prior, str) or hasattr(prior, "__fspath__"):
        from rhubm_qp.prior import load_prior

        prior = load_prior(prior)
    return FramePrior(prior)


__all__ = ["FramePrior", "as_frame_prior"]
