"""Drive an IK step method along a hand trajectory (dissertation sections 3.5 and 6.1.1).

For each trajectory point k the tracker iterates (eq. 6.4 / 6.10)::

    q <- q + step(e),    e = [p_k - p(q); log(R_k R(q)^T)]   (base frame, [m; rad])

from the previous point's result until the pose is within ``tol_mm`` and ``tol_deg`` (the
dissertation's 1 mm / 1 deg) or ``max_iter`` steps were taken. A large error is subdivided as in
section 3.5 (eq. 3.8, ``omega = phi / n K``): each iteration commands ``e / n`` with
``n = ceil(max(|e_p| / MAX_STEP_POSITION_M, |e_r| / MAX_STEP_ANGLE_RAD))``, so no single step
is asked for more than 10 mm or 5 deg and a big jump takes several steps. A point that does not
converge is flagged and the next point starts from where it stopped.

**Restarts.** A method that holds hard joint limits (the QP twins) can be trapped: with
joints at their limits the hand target of the next point may not be reachable by local steps
even though another posture reaches it (this happens after the hand was out of reach: the arm
stretched into its limits, and which joints it left there depends on the QP solver's choice
among near-equal steps). A point that does not converge from the previous point's posture is
(or whose step failed: a solver may fail at one posture and not at another) is then solved
again, with the same method and ``max_iter``, from each of these starts in turn:
the posture of the last converged point, the track's start, and the middle of the joint
ranges; the first that converges is taken and the point's status is ``"restarted"`` (flagged:
the posture jumps there). If none converges the point keeps its first attempt (no jump). A
target farther from the base than the shoulder's distance plus the arm's length (the reach of
any posture) is not retried. A method with joint speed limits is never restarted (a jump would
break them): it returns to the path within its speeds. Restarts are the method's choice
(``restarts`` attribute): on for the QP twins; off by default for a
:class:`~rhubm_qp.ik.QPMethod` of your terms, since a restart's long way from another start
can leave a linearised limit of yours (a plane the hand stays above) broken by the
second-order remainder of its steps; turn them on with ``QPMethod(..., restarts=True)`` or
``track(..., restarts=True)``. The closed forms hold no hard limits and are not restarted.

The loop is the hot path of every evaluation (about 600 000 steps): one forward-kinematics and
Jacobian evaluation per posture (``model.single_kinematics()``, no validation; the step
methods reuse it through ``StepState.kinematics`` and ``StepState.jacobian``; a point's first
iteration reuses the kinematics of the posture the previous point ended on, which its last
check computed), the rotation log in plain floats, and a 6 x 6 symmetric eigen-solve in the
closed-form methods.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.joints import NUM_JOINTS
from rhubm_qp.body.rotations import pose_error, pose_error_single
from rhubm_qp.body.validation import as_configuration, check_hand_poses, check_tolerances
from rhubm_qp.criteria.step_state import StepState
from rhubm_qp.exceptions import RhubmError, TermShapeError, TrackingError
from rhubm_qp.ik.phases import Schedule, load_schedule
from rhubm_qp.ik.registry import get_method
from rhubm_qp.ik.result import TrackResult, summary, weight_rows
from rhubm_qp.ik.state import Status

Array = NDArray[np.float64]

__all__ = ["MAX_ITERATIONS", "MAX_STEP_ANGLE_RAD", "MAX_STEP_POSITION_M", "TrackResult", "track"]

#: Largest position error one iteration is asked to remove [m] (section 3.5 subdivision).
MAX_STEP_POSITION_M = 0.010
#: Largest rotation one iteration is asked to remove [rad] (5 deg).
MAX_STEP_ANGLE_RAD = math.radians(5.0)
#: Most steps per trajectory point ``max_iter`` may ask for (a bound on the work per frame).
MAX_ITERATIONS = 10_000
#: Step statuses that are not a fallback.
_PLAIN = frozenset({Status.OK, Status.DAMPED})


def _context_factory(schedule: Schedule | None, hand: Array) -> Any:
    """Per-frame criterion contexts: the reference trajectory's twist and the payload."""
    from rhubm_qp.criteria import CriterionContext

    n = hand.shape[0]
    if n > 1:
        twist = pose_error(hand[:-1], hand[1:]).error6  # motion from point k-1 to k
        directions = np.concatenate([twist[:1], twist], axis=0)  # point 0: toward point 1
    else:
        directions = np.zeros((1, 6))
    payload = schedule.payload_kg if schedule is not None else 0.0
    # the first point's context checked (shape, finiteness, the payload); the others are made
    # of the same validated numbers, without the checks (one context per point)
    checked = CriterionContext(direction=directions[0], payload=payload)
    payload = checked.payload

    def context(k: int) -> Any:
        if k == 0:
            return checked
        return CriterionContext.unchecked(np.array(directions[k], dtype=float), payload)

    return context


def track(
    model: Any,
    hand: Any,
    q0: Any,
    method: Any = "ln",
    schedule: str | Schedule | None = None,
    tol_mm: float = 1.0,
    tol_deg: float = 1.0,
    max_iter: int = 50,
    solver: str | None = None,
    *,
    time: Any = None,
    task: str | None = None,
    restarts: bool | None = None,
    **method_options: Any,
) -> TrackResult:
    """Track hand poses with an IK step method, point by point (module docstring).

    Args:
        model: The :class:`~rhubm_qp.body.model.UpperBodyModel`.
        hand: Target hand (palm-centre) poses in the base frame, (N, 4, 4) [m].
        q0: Start posture [rad], (10,). Outside the limits is allowed and reported
            (``start_violations``). A method with hard joint limits (``hard_limits`` True, the
            QP methods by default) starts from ``q0`` projected into the limits (clipped per
            joint), so that no frame it returns lies outside them; the first point then
            converges from there.
        method: A registered name (``"ln"``, ``"qp_cwm"``, ...: :func:`rhubm_qp.ik.method_names`),
            ``"module.path:recipe"``, either with ``":options"`` (see :mod:`rhubm_qp.ik.registry`),
            or a method object (:class:`~rhubm_qp.ik.StepMethod`).
        schedule: A phase schedule (name, path or :class:`~rhubm_qp.ik.phases.Schedule`): the
            dominant criterion per point for the gradient weights, and the payload.
        tol_mm: Position tolerance [mm] (1 mm in the dissertation), in (0, 50]
            (:data:`rhubm_qp.body.validation.MAX_TOL_MM`).
        tol_deg: Orientation tolerance [deg] (1 deg in the dissertation), in (0, 45].
        max_iter: Most steps per trajectory point, in [0, :data:`MAX_ITERATIONS`].
        solver: QP solver name (QP methods only).
        time: The trajectory's times [s] (N,), increasing, or None: the methods' steps see the
            time from the previous point (``StepState.frame_dt``; velocity limits on a frame's
            total change use it, else their own default frame rate).
        task: The task's name, or None: handed to the steps (``StepState.task``) and to a
            method that predicts postures directly (``lookup``).
        restarts: Solve a point that does not converge again from other starts (module
            docstring, *Restarts*). None (default): as the method says (its ``restarts``
            attribute: True for the QP twins ``qp``, ``qp_wln``, ``qp_cwm`` and any
            :func:`~rhubm_qp.ik.qp_method`, False for a :class:`~rhubm_qp.ik.QPMethod` you
            build and for the closed forms); True: for every method without speed limits;
            False: never.
        **method_options: Options of the method's recipe (e.g. ``A``, ``B``, ``k``; text values
            are converted to the recipe's declared types).

    Returns:
        A :class:`TrackResult`. Points that do not converge are flagged, never raised.

    Raises:
        TrackingError: Bad ``hand`` (shape, non-finite, not rigid; the message names the
            frame), bad ``q0`` or bad tolerances.
        MethodError: An unknown method, or an unknown or invalid option (a TrackingError).
        ScheduleError: A schedule that cannot be read.
    """
    if not (hasattr(model, "single_kinematics") and hasattr(model, "lower")):
        raise TrackingError(
            f"model: expected an UpperBodyModel (rhubm_qp.UpperBodyModel(subject)), got "
            f"{type(model).__name__}"
        )
    poses = check_hand_poses(hand)
    try:
        start, single = as_configuration(q0, "q0")
    except RhubmError as exc:
        raise TrackingError(str(exc)) from None
    if not single:
        raise TrackingError(f"q0: expected one posture of shape (10,), got {np.shape(q0)}")
    check_tolerances(tol_mm, tol_deg, TrackingError)
    tol_p = float(tol_mm) / 1000.0
    tol_r = math.radians(float(tol_deg))
    if (
        isinstance(max_iter, bool)
        or not isinstance(max_iter, int | np.integer)
        or not 0 <= max_iter <= MAX_ITERATIONS
    ):
        raise TrackingError(
            f"max_iter: expected an integer in [0, {MAX_ITERATIONS}], got {max_iter!r}"
        )
    stepper = get_method(method, solver=solver, **method_options)
    sched = None if schedule is None else load_schedule(schedule)

    n = poses.shape[0]
    frame_dt = _frame_times(time, n)
    predict = getattr(stepper, "predict_trajectory", None)
    if predict is not None:  # a method without IK steps (the lookup): postures directly
        return predict(model, poses, start[0], tol_p, tol_r, time=time, task=task)
    if sched is not None:
        from rhubm_qp.criteria import get_criterion

        table = sched.phase_at(n)
        phase_names: tuple[str | None, ...] = table.names
        criterion_names: tuple[str | None, ...] = table.criteria
        criteria = {c: get_criterion(c) for c in set(criterion_names) if c is not None}
    else:
        phase_names = criterion_names = (None,) * n
        criteria = {}
    needs_context = bool(criteria) and stepper.uses_criterion
    context_at = _context_factory(sched, poses) if needs_context else None

    kinematics = model.single_kinematics()
    q_out = np.empty((n, NUM_JOINTS))
    pos_out = np.empty(n)
    ang_out = np.empty(n)
    iters_out = np.zeros(n, dtype=np.int64)
    converged = np.zeros(n, dtype=bool)
    damped = np.zeros(n, dtype=bool)
    fallback = np.zeros(n, dtype=bool)
    weights_out = np.full((n, 3, NUM_JOINTS), np.nan)
    status: list[Status | str] = []
    errors: list[str] = []
    error = np.empty(6)
    state = StepState(q_prev=None, kinematics=kinematics, task=task, targets=poses)
    q = start[0].copy()
    # the joint ranges the method holds: its own (qp_human's anatomical ones), else the model's
    ranges = getattr(stepper, "joint_ranges", None)
    lower, upper = (model.lower, model.upper) if ranges is None else (ranges.lower, ranges.upper)
    if stepper.hard_limits:
        np.clip(q, lower, upper, out=q)
    # a method whose targets move with the point (the posture prior) steps at every point
    every = bool(getattr(stepper, "step_every_frame", False))
    # a position-only method (tracks_orientation False, rhubm_qp.prediction): the orientation
    # error neither counts for convergence nor is commanded; its own terms decide the rotation
    orient = bool(getattr(stepper, "tracks_orientation", True))
    last_weights: Any = None
    recorded: Any = None
    weight_row = np.full((3, NUM_JOINTS), np.nan)
    # the hand pose and Jacobian at q, fresh while no step has been handed them: a point that
    # ended on a check (converged, or out of iterations) leaves them fresh for the next point,
    # which starts at the same posture; after any step (taken or failed) they are recomputed
    pose, jac = kinematics(q)
    fresh = True
    velocity_limits = getattr(stepper, "velocity_limits", None)
    if restarts is None:
        restarts = bool(getattr(stepper, "restarts", False))
    restart = bool(restarts) and velocity_limits is None
    if restart:
        middle = np.clip(0.5 * (lower + upper), lower, upper)
        base_reach = _reach(model)
    anchor = q  # the posture of the last converged point (a restart's first start)
    prepare = getattr(stepper, "prepare_track", None)
    if prepare is not None:  # work shared by the track's steps, done once (QPMethod)
        prepare(model, state)

    def attempt(q: Array, k: int, target: Array) -> tuple[Any, ...]:
        """Steps from ``q`` toward the point's target: (q, pos, ang, steps, converged, status,
        error, damped, fallback, weights)."""
        nonlocal pose, jac, fresh
        frame_status: Status | str = ""
        frame_error = ""
        was_damped = used_fallback = met = False
        weights: Any = None
        it = 0
        while True:
            if not fresh:
                pose, jac = kinematics(q)
                fresh = True
            pos, ang = pose_error_single(pose, target, error)
            if not orient:
                ang = 0.0
                error[3:] = 0.0
            if pos <= tol_p and ang <= tol_r and not (every and it == 0 and k > 0):
                met = True
                break
            if it == max_iter:
                break
            sub = max(pos / MAX_STEP_POSITION_M, ang / MAX_STEP_ANGLE_RAD)
            command = error / math.ceil(sub) if sub > 1.0 else error
            state.jacobian = jac
            fresh = False  # a step may move the kinematics record or change what it was handed
            try:
                result = stepper.step(model, q, command, state)
            except TermShapeError:
                raise  # a term of the wrong shape: no frame of it can be right
            except RhubmError as exc:
                frame_status, frame_error = Status.STEP_FAILED, str(exc)
                break
            dq = result.dq
            if not math.isfinite(float(dq.sum())):
                frame_status = Status.STEP_FAILED
                frame_error = "the method returned a non-finite step"
                break
            state.q_prev = q
            q = q + dq
            it += 1
            if result.damped:
                was_damped = True
            if result.status not in _PLAIN:
                used_fallback = True
                frame_status = _status(result.status)
            weights = result.weights
        return (q, pos, ang, it, met, frame_status, frame_error, was_damped, used_fallback, weights)

    for k in range(n):
        target = poses[k]
        name = criterion_names[k]
        state.phase = phase_names[k]
        state.criterion = criteria.get(name) if name is not None else None
        state.context = context_at(k) if (context_at is not None and name is not None) else None
        state.frame = k
        state.frame_target = target
        state.frame_start = q
        state.frame_dt = None if frame_dt is None else frame_dt[k]
        first = attempt(q, k, target)
        outcome = first
        restarted = False
        if restart and not first[4] and float(np.linalg.norm(target[:3, 3])) <= base_reach:
            kept = state.q_prev, state.frame_start
            for seed in (anchor, start[0], middle):
                seed = np.clip(seed, lower, upper)
                state.frame_start = seed
                state.q_prev = None
                fresh = False
                again = attempt(seed, k, target)
                if again[4] and again[5] != Status.STEP_FAILED:
                    outcome, restarted = again, True
                    break
            if not restarted:  # keep the first attempt: its posture, state and kinematics
                state.q_prev, state.frame_start = kept
                fresh = False
        q, pos, ang, it, met, frame_status, frame_error, was_damped, used_fallback, weights = (
            outcome
        )
        if it:  # the weights of the last step taken (a point met at once keeps the former)
            last_weights = weights
        converged[k] = met
        damped[k] = was_damped
        fallback[k] = used_fallback
        if met:
            anchor = q
        q_out[k] = q
        pos_out[k] = pos
        ang_out[k] = ang
        iters_out[k] = it
        if last_weights is not recorded:  # the weights in force changed: convert once
            recorded = last_weights
            weight_row = weight_rows(last_weights)
        weights_out[k] = weight_row
        # a restarted point keeps the first attempt's reason, if its step failed
        errors.append(first[6] if restarted else frame_error)
        if restarted:
            status.append(Status.RESTARTED)
        elif frame_status:
            status.append(frame_status)
        elif not met:
            status.append(Status.NOT_CONVERGED)
        else:
            status.append(Status.DAMPED if was_damped else Status.OK)

    failed = np.array([s == Status.STEP_FAILED for s in status], dtype=bool)
    jumped = np.array([s == Status.RESTARTED for s in status], dtype=bool)
    flags = ~converged | fallback | failed | jumped
    # Not model.within_limits: an unconstrained method may wind a joint past 4 pi, which the
    # model's input check would take for degrees. A method with limits of its own says itself.
    check = getattr(stepper, "outside_limits", None)
    if check is not None:
        outside = np.asarray(check(model, q_out), dtype=bool)
    else:
        outside = np.any((q_out < lower) | (q_out > upper), axis=1)
    violations = tuple(
        model.check_start(start[0]) if ranges is None else _violations(ranges, start[0])
    )
    if violations and stepper.hard_limits:
        violations += ("start projected into the limits (hard-limit method)",)
    messages = summary(
        violations, flags, converged, damped, outside, fallback, failed, n, restarted=jumped
    )
    return TrackResult(
        q=q_out,
        converged=converged,
        position_error=pos_out,
        angle_error=ang_out,
        iterations=iters_out,
        weights=weights_out,
        flags=flags,
        damped=damped,
        outside_limits=outside,
        status=tuple(status),
        phase=phase_names,
        criterion=criterion_names,
        method=str(stepper.name),
        schedule=None if sched is None else sched.name,
        start_violations=violations,
        messages=messages,
        errors=tuple(errors),
    )


def _reach(model: Any) -> float:
    """An upper bound of the hand's distance from the base [m] over every posture: the
    shoulder's distance from the base (the torso turns about it) plus the arm's length, 1 %
    over (a target beyond it is out of reach for any posture)."""
    marks = model.landmarks(np.zeros(NUM_JOINTS))
    shoulder = float(np.linalg.norm(marks["shoulder"]))
    hand = model.hand_pose(np.zeros(NUM_JOINTS))[:3, 3]
    arm = float(np.linalg.norm(hand - marks["shoulder"]))
    return 1.01 * (shoulder + arm)


def _frame_times(time: Any, n: int) -> Array | None:
    """Time [s] from the previous point to each point (N,) (the first: the next interval), or
    None without times.

    Raises:
        TrackingError: Times that are not N finite, increasing numbers.
    """
    if time is None:
        return None
    t = np.asarray(time, dtype=float).reshape(-1)
    if t.shape != (n,) or not np.all(np.isfinite(t)) or (n > 1 and not np.all(np.diff(t) > 0)):
        raise TrackingError(
            f"time: expected {n} finite, increasing times [s] (one per hand pose), got shape "
            f"{np.shape(time)}"
        )
    if n == 1:
        return None
    dt = np.empty(n)
    dt[1:] = np.diff(t)
    dt[0] = dt[1]
    return dt


def _violations(ranges: Any, q0: Array) -> list[str]:
    from rhubm_qp.body.joints import JOINT_NAMES

    return list(ranges.violations(q0, JOINT_NAMES))


def _status(value: Status | str) -> Status | str:
    """A method's step status as a :class:`Status` where it is one (else its own string)."""
    try:
        return Status(value)
    except ValueError:
        return value
