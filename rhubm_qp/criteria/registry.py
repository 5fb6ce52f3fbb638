"""The criteria by name: :data:`CRITERIA`, :func:`get_criterion` and :func:`as_criterion`.

Above every criterion module (it imports them to list their instances) and below their users
(the weights, the tasks and limits, the tracker, the analyses): the base class
(:mod:`rhubm_qp.criteria.criterion`) resolves no names itself, so no criterion module imports
the package it is part of.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

from rhubm_qp.criteria.criterion import Criterion, _DuckCriterion
from rhubm_qp.criteria.gravity_load import GL
from rhubm_qp.criteria.manipulability import AM, LM
from rhubm_qp.criteria.mechanical_advantage import AMA, LMA
from rhubm_qp.criteria.velocity_ratio import AVR, LVR
from rhubm_qp.exceptions import CriterionError

__all__ = ["CRITERIA", "as_criterion", "get_criterion"]

#: The criteria by name.
CRITERIA: Mapping[str, Criterion] = MappingProxyType(
    {c.name: c for c in (LM, AM, LVR, AVR, LMA, AMA, GL)}
)


def get_criterion(name: str | Criterion) -> Criterion:
    """The criterion called ``name`` (case-insensitive); a :class:`Criterion` passes through.

    Raises:
        CriterionError: Unknown name; the message lists the valid ones.
    """
    if isinstance(name, Criterion):
        return name
    key = str(name).strip().upper()
    if key not in CRITERIA:
        raise CriterionError(f"unknown criterion {name!r}; expected one of: {', '.join(CRITERIA)}")
    return CRITERIA[key]


def as_criterion(criterion: Any) -> Criterion:
    """A :class:`Criterion` for ``criterion``: a Criterion passes through, a name resolves
    through :func:`get_criterion`; an object with only ``name``,
    ``maximize`` and ``value(model, q, context)`` (the former duck-typed protocol) is wrapped
    (deprecated: subclass :class:`Criterion` and write ``evaluate``).

    Raises:
        CriterionError: Not a criterion, a name or an object with ``value``.
    """
    if isinstance(criterion, Criterion):
        return criterion
    if isinstance(criterion, str):
        return get_criterion(criterion)
    if not callable(getattr(criterion, "value", None)):
        raise CriterionError(
            f"expected a Criterion (rhubm_qp.criteria.Criterion) or a criterion name, got "
            f"{type(criterion).__name__}"
        )
    warnings.warn(
        f"a duck-typed criterion ({type(criterion).__name__} with value()) is deprecated: "
        "subclass rhubm_qp.criteria.Criterion and write evaluate(model, q, context)",
        DeprecationWarning,
        stacklevel=2,
    )
    return _DuckCriterion(criterion)
