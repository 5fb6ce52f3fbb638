"""What a posture prior sees: the hand pose relative to the shoulder, scaled by the arm.

Feature definition ``"wrist-shoulder/1"`` (one row per hand pose, dimensionless):

=======  ===================================================================================
column   value
=======  ===================================================================================
0-2      ``(p_wrist - p_shoulder0) / L`` in the base frame (x forward, y up, z right), where
         ``p_wrist = p_hand + D4 y_hand`` is the wrist centre implied by the hand pose (the
         palm centre lies D4 distal of it along the hand's proximal axis ``y_hand``),
         ``p_shoulder0`` is the model's shoulder centre with the torso upright (the shoulder
         at ``q = 0``) and ``L = D2 + D3`` the arm length (upper arm + forearm) [m / m]
3-11     ``w_rot * R_hand`` row by row (the hand's rotation matrix in the base frame)
(12)     ``w_phase * s`` with ``s`` in [0, 1] the phase (time / duration), when ``w_phase > 0``
(+T)     ``w_task * onehot(task)`` over :attr:`PriorFeatures.tasks`, when ``w_task > 0``
=======  ===================================================================================

Why these: the hand's position relative to the shoulder, in units of the arm's length, makes
people of different size comparable; the wrist centre (not the palm) removes the hand length
and measured better than the palm centre (LOPO on the shipped data, right arm, 5-NN lookup:
8.0 vs 9.0 deg mean arm-joint RMS); the rotation weight 0.3 is the sketch's and measured best
among 0.1-1.0. The base frame (the lumbar base) and the upright shoulder are used, not the
torso's own frame: the target hand pose is what is known before the posture is, and the torso
motion is part of what the prior predicts. Phase and task are optional: with a smooth regressor
the task-free prior measured better than the per-task one, and the phase did not help.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.exceptions import PriorError

Array = NDArray[np.float64]

FEATURE_DEFINITION = "wrist-shoulder/1"


@dataclass(frozen=True)
class PriorFeatures:
    """The feature map of a posture prior (module docstring).

    Attributes:
        w_rot: Weight of the nine hand-rotation entries.
        w_phase: Weight of the phase (0: not a feature).
        w_task: Weight of the task one-hot (0: task-free).
        tasks: Task names of the one-hot columns (used only when ``w_task > 0``).
        definition: The feature definition's name and version.
    """

    w_rot: float = 0.3
    w_phase: float = 0.0
    w_task: float = 0.0
    tasks: tuple[str, ...] = field(default=())
    definition: str = FEATURE_DEFINITION

    def __post_init__(self) -> None:
        for name in ("w_rot", "w_phase", "w_task"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value >= 0.0):
                raise PriorError(
                    f"PriorFeatures.{name}: expected a finite number >= 0, got {value!r}"
                )
        if self.definition != FEATURE_DEFINITION:
            raise PriorError(
                f"unknown feature definition {self.definition!r}; this version knows "
                f"{FEATURE_DEFINITION!r}"
            )
        if self.w_task > 0.0 and not self.tasks:
            raise PriorError("PriorFeatures: w_task > 0 needs the task names (tasks=...)")
        object.__setattr__(self, "tasks", tuple(str(t) for t in self.tasks))

    @property
    def size(self) -> int:
        """Number of feature columns."""
        return 12 + (self.w_phase > 0.0) + (len(self.tasks) if self.w_task > 0.0 else 0)

    def to_dict(self) -> dict[str, Any]:
        """The definition as plain JSON-able data (stored in a prior file)."""
        return {
            "definition": self.definition,
            "w_rot": float(self.w_rot),
            "w_phase": float(self.w_phase),
            "w_task": float(self.w_task),
            "tasks": list(self.tasks),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PriorFeatures:
        """Inverse of :meth:`to_dict`."""
        try:
            return cls(
                w_rot=float(data["w_rot"]),
                w_phase=float(data["w_phase"]),
                w_task=float(data["w_task"]),
                tasks=tuple(data["tasks"]),
                definition=str(data["definition"]),
            )
        except (KeyError, TypeError, ValueError) as err:
            raise PriorError(f"bad feature definition {data!r}: {err}") from None

    # ------------------------------------------------------------------ compute
    def anchor(self, model: Any) -> tuple[Array, float, float]:
        """``(p_shoulder0 [m] (3,), L [m], D4 [m])`` of a model: what the features need."""
        s = model.subject
        shoulder0 = np.asarray(model.landmarks(np.zeros(10))["shoulder"], dtype=float)
        return shoulder0, float(s.upper_arm + s.forearm), float(model.hand_length)

    def compute(
        self,
        model: Any,
        hand: Any,
        phase: Any = None,
        task: str | None = None,
    ) -> Array:
        """Features (N, size) of hand poses (N, 4, 4) or (4, 4) [m] in the base frame.

        Args:
            model: The person's :class:`~rhubm_qp.body.model.UpperBodyModel`.
            hand: Hand (palm-centre) poses in the base frame.
            phase: Phase per pose in [0, 1], (N,) or a number; None: ``linspace(0, 1, N)``
                (the poses are one whole trial). Used only when ``w_phase > 0``.
            task: Task name (one of :attr:`tasks`); needed only when ``w_task > 0``.

        Raises:
            PriorError: Bad hand poses, phase or task.
        """
        h = np.asarray(hand, dtype=float)
        if h.ndim == 2:
            h = h[None]
        if h.ndim != 3 or h.shape[1:] != (4, 4) or not np.all(np.isfinite(h)):
            raise PriorError(
                f"hand poses: expected finite (N, 4, 4) or (4, 4) transforms, got shape "
                f"{np.shape(hand)}"
            )
        shoulder0, arm, hand_length = self.anchor(model)
        return self._compute(h, shoulder0, arm, hand_length, phase, task)

    def _compute(
        self,
        h: Array,
        shoulder0: Array,
        arm: float,
        hand_length: float,
        phase: Any = None,
        task: str | None = None,
    ) -> Array:
        n = h.shape[0]
        out = np.empty((n, self.size))
        rot = h[:, :3, :3]
        out[:, :3] = (h[:, :3, 3] + hand_length * rot[:, :, 1] - shoulder0) / arm
        out[:, 3:12] = self.w_rot * rot.reshape(n, 9)
        col = 12
        if self.w_phase > 0.0:
            s = np.linspace(0.0, 1.0, n) if phase is None else np.asarray(phase, dtype=float)
            s = np.broadcast_to(s, (n,)) if s.ndim == 0 or s.shape == (1,) else s
            if s.shape != (n,) or not np.all(np.isfinite(s)):
                raise PriorError(
                    f"phase: expected {n} finite values in [0, 1], got {np.shape(phase)}"
                )
            out[:, col] = self.w_phase * s
            col += 1
        if self.w_task > 0.0:
            out[:, col:] = 0.0
            out[:, col + self.task_index(task)] = self.w_task
        return out

    def task_index(self, task: str | None) -> int:
        """Column of ``task`` in the one-hot."""
        if task not in self.tasks:
            raise PriorError(
                f"task {task!r} is not one the prior was trained with: {', '.join(self.tasks)} "
                "(a task-free prior, w_task = 0, takes any task)"
            )
        return self.tasks.index(str(task))


def stack_features(
    features: PriorFeatures, items: Sequence[tuple[Any, Array, str | None]]
) -> Array:
    """Features of several trials stacked: ``items`` are ``(model, hand (N,4,4), task)``."""
    return np.vstack([features.compute(m, h, task=t) for m, h, t in items])
