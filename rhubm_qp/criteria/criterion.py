"""The base class of the performance criteria (dissertation section 2.3).

A criterion is a scalar function ``f(q)`` of the posture, to be maximised or minimised, with its
gradient ``df/dq`` [unit of f per rad]. To add one, subclass :class:`Criterion` in its own
module and write :meth:`Criterion.evaluate` for a batch of postures; the gradient then comes
from central differences (eq. 6.19) until you also write :meth:`Criterion.evaluate_gradient`::

    class HandHeight(Criterion):
        name = "HH"
        maximize = True

        def evaluate(self, model, q, context):
            return model.landmarks(q)["hand"][:, 1]  # q: a float (N, 10) array

The hot paths (tracking, the WLN_CWM weights, the QP tasks) evaluate one posture at a time on
the kinematics they already computed (:class:`~rhubm_qp.body.kinematics.PostureKinematics`, the one
per-posture record) through the public single-posture API :meth:`Criterion.value_at` and
:meth:`Criterion.gradient_at`. These fall back to the batched methods; override them for speed
(the built-in criteria do, with one-posture versions of the same formulas, equal to the batched
ones to rounding; the tests hold them to 1e-12).

This base class is the one criterion protocol: the tasks, limits, weights and analyses take a
:class:`Criterion` (or a name, :func:`~rhubm_qp.criteria.get_criterion`). An object that only
duck-types ``name``, ``maximize`` and ``value(model, q, context)`` is wrapped by
:func:`~rhubm_qp.criteria.as_criterion` (deprecated; its gradient then comes from this class's
central differences). The names are resolved in :mod:`rhubm_qp.criteria.registry`, above the
criteria: this module imports none of them.
"""

from __future__ import annotations

import warnings
from abc import ABC, abstractmethod
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.joints import NUM_JOINTS
from rhubm_qp.body.validation import as_configuration
from rhubm_qp.criteria.context import CriterionContext
from rhubm_qp.exceptions import CriterionError, RhubmError

if TYPE_CHECKING:
    from rhubm_qp.body.kinematics import PostureKinematics
    from rhubm_qp.body.model import UpperBodyModel

Array = NDArray[np.float64]

#: Default step of the central differences [rad].
DEFAULT_STEP = 1e-6
#: Postures per evaluation of the stacked central differences (bounds the memory).
_CHUNK = 1024
#: The 2 x 10 perturbations +h e_i, then -h e_i.
_SIGNS = np.concatenate([np.eye(NUM_JOINTS), -np.eye(NUM_JOINTS)])


class Criterion(ABC):
    """A performance criterion ``f(q)``.

    Attributes:
        name: Short name (``"LM"``, ``"AVR"``, ...), the key in :data:`rhubm_qp.criteria.CRITERIA`.
        maximize: True if humans are taken to maximise it (manipulability, velocity ratio,
            mechanical advantage), False if to minimise it (gravity load).

    The public methods take ``q`` [rad] of shape (10,) or (N, 10), validate it once and return
    a float / (10,) for one posture, (N,) / (N, 10) for a batch.
    """

    name: str = ""
    maximize: bool = True

    # ------------------------------------------------------------ to implement
    @abstractmethod
    def evaluate(self, model: UpperBodyModel, q: Array, context: CriterionContext | None) -> Array:
        """Values (N,) for postures ``q`` (N, 10) (a float array, already validated)."""

    def evaluate_gradient(
        self, model: UpperBodyModel, q: Array, context: CriterionContext | None
    ) -> Array:
        """Gradients (N, 10) for postures ``q`` (N, 10); central differences unless overridden."""
        return self.evaluate_numeric_gradient(model, q, context, DEFAULT_STEP)

    # ------------------------------------------------- one posture, unchecked
    def value_at(
        self,
        model: UpperBodyModel,
        kinematics: PostureKinematics,
        context: CriterionContext | None = None,
    ) -> float:
        """``f`` at the posture ``kinematics`` holds (a
        :class:`~rhubm_qp.body.kinematics.PostureKinematics` of ``model``: its frames and Jacobian
        are reused; no input validation). Default: :meth:`evaluate` of that posture."""
        return float(self.evaluate(model, kinematics.q[None, :], context)[0])

    def gradient_at(
        self,
        model: UpperBodyModel,
        kinematics: PostureKinematics,
        context: CriterionContext | None = None,
    ) -> Array:
        """``df/dq`` (10,) [unit of f per rad] at the posture ``kinematics`` holds (a new
        array, no input validation). Default: :meth:`evaluate_gradient` of that posture."""
        return self.evaluate_gradient(model, kinematics.q[None, :], context)[0]

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        # Deprecated: the single-posture methods were the private _value_single and
        # _gradient_single; a subclass that still overrides them keeps working, with a warning.
        for old, new in (("_value_single", "value_at"), ("_gradient_single", "gradient_at")):
            if old in cls.__dict__ and new not in cls.__dict__:
                warnings.warn(
                    f"{cls.__name__}.{old} is deprecated; override {new} (the same arguments)",
                    DeprecationWarning,
                    stacklevel=2,
                )
                setattr(cls, new, _with_default_context(cls.__dict__[old]))

    # ----------------------------------------------------------------- public
    def value(self, model: UpperBodyModel, q: Any, context: CriterionContext | None = None) -> Any:
        """The criterion at ``q``: a float for (10,), an (N,) array for (N, 10)."""
        arr, single = as_configuration(q)
        out = self.evaluate(model, arr, context)
        return float(out[0]) if single else out

    def gradient(
        self, model: UpperBodyModel, q: Any, context: CriterionContext | None = None
    ) -> Array:
        """``df/dq`` [unit of f per rad], (10,) or (N, 10); analytic where the class has it."""
        arr, single = as_configuration(q)
        out = self.evaluate_gradient(model, arr, context)
        return out[0] if single else out

    def numeric_gradient(
        self,
        model: UpperBodyModel,
        q: Any,
        context: CriterionContext | None = None,
        h: float = DEFAULT_STEP,
    ) -> Array:
        """Central differences ``(f(q + h e_i) - f(q - h e_i)) / 2h`` per joint (eq. 6.19).

        Args:
            h: Step [rad] > 0.
        """
        arr, single = as_configuration(q)
        if not h > 0.0:
            raise CriterionError(f"h: expected a step > 0 rad, got {h!r}")
        out = self.evaluate_numeric_gradient(model, arr, context, float(h))
        return out[0] if single else out

    def evaluate_numeric_gradient(
        self,
        model: UpperBodyModel,
        q: Array,
        context: CriterionContext | None,
        h: float,
    ) -> Array:
        """Central differences for a validated (N, 10) batch: all 20 N postures in one call."""
        n = q.shape[0]
        out = np.empty((n, NUM_JOINTS))
        for start in range(0, n, _CHUNK):  # a loop over chunks of frames, to bound memory
            block = q[start : start + _CHUNK]
            m = block.shape[0]
            stacked = (block[:, None, :] + h * _SIGNS[None]).reshape(m * 2 * NUM_JOINTS, NUM_JOINTS)
            f = self.evaluate(model, stacked, _repeat_rows(context, n, m, start)).reshape(
                m, 2, NUM_JOINTS
            )
            out[start : start + m] = (f[:, 0] - f[:, 1]) / (2.0 * h)
        return out

    def __repr__(self) -> str:
        goal = "maximise" if self.maximize else "minimise"
        return f"<{type(self).__name__} {self.name} ({goal})>"


def _repeat_rows(
    context: CriterionContext | None, n: int, m: int, start: int
) -> CriterionContext | None:
    """The context for the stacked perturbations of postures ``start .. start + m``."""
    if context is None or context.direction is None or context.direction.ndim == 1:
        return context
    rows = context.direction
    if rows.shape[0] == n:
        rows = rows[start : start + m]
    elif rows.shape[0] != 1:
        raise CriterionError(
            f"direction has {rows.shape[0]} rows for {n} posture(s); expected 1 or one per posture"
        )
    return context.replace(direction=np.repeat(rows, 2 * NUM_JOINTS, axis=0))


def _with_default_context(method: Any) -> Any:
    """``method(self, model, kinematics, context)`` with ``context=None`` by default."""

    def adapted(
        self: Any, model: Any, kinematics: Any, context: CriterionContext | None = None
    ) -> Any:
        return method(self, model, kinematics, context)

    return adapted


class _DuckCriterion(Criterion):
    """A duck-typed criterion (``name``, ``maximize``, ``value(model, q, context)``, optionally
    ``gradient``) seen through the base class: batched values, the base class's central
    differences where it has no gradient."""

    def __init__(self, criterion: Any) -> None:
        self.criterion = criterion

    # Read through to the wrapped object (which may change them), not copied.
    @property
    def name(self) -> str:  # type: ignore[override]
        return str(getattr(self.criterion, "name", "") or type(self.criterion).__name__)

    @property
    def maximize(self) -> bool:  # type: ignore[override]
        return bool(getattr(self.criterion, "maximize", True))

    def evaluate(self, model: UpperBodyModel, q: Array, context: CriterionContext | None) -> Array:
        try:  # written for batches: one call
            values = np.asarray(self.criterion.value(model, q, context), dtype=float).reshape(-1)
            if values.shape == (q.shape[0],):
                return values
        except (TypeError, ValueError, IndexError, RhubmError):
            pass  # written for one posture only: one call per posture
        return np.array(
            [
                float(np.asarray(self.criterion.value(model, row, context)).reshape(-1)[0])
                for row in q
            ]
        )

    def evaluate_gradient(
        self, model: UpperBodyModel, q: Array, context: CriterionContext | None
    ) -> Array:
        gradient = getattr(self.criterion, "gradient", None)
        if not callable(gradient):
            return super().evaluate_gradient(model, q, context)
        rows = [np.asarray(gradient(model, row, context), dtype=float).reshape(-1) for row in q]
        out = np.array(rows)
        if out.shape != q.shape or not np.all(np.isfinite(out)):
            raise CriterionError(
                f"criterion {self.name!r}: gradient must be 10 finite values per posture, got "
                f"shape {out.shape}"
            )
        return out
