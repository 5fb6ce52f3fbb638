"""``rhubm_qp.tasks.Kinematics``: deprecated, merged into the one per-posture kinematics record,
:class:`rhubm_qp.kinematics.PostureKinematics` (``model.single_kinematics()``)."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from rhubm_qp.exceptions import TaskDefinitionError
from rhubm_qp.kinematics import PostureKinematics


def _warn(what: str) -> None:
    warnings.warn(
        f"rhubm_qp.tasks.{what} is deprecated: the tasks read a "
        "rhubm_qp.kinematics.PostureKinematics (model.single_kinematics().at(q))",
        DeprecationWarning,
        stacklevel=3,
    )


class Kinematics:
    """Deprecated. ``Kinematics.from_model(model, q)`` gives ``model.single_kinematics().at(q)``;
    ``Kinematics(q, jacobian, posture=kinematics)`` gives that kinematics holding ``q`` and the
    Jacobian (``kinematics.adopt(q, jacobian)``)."""

    def __new__(  # type: ignore[misc]
        cls,
        q: Any,
        jacobian: Any,
        transform_hand_to_base: Any = None,
        posture: PostureKinematics | None = None,
    ) -> PostureKinematics:
        _warn("Kinematics(q, jacobian, ...)")
        if posture is None:
            raise TaskDefinitionError(
                "Kinematics(q, jacobian) without a model: use "
                "model.single_kinematics().adopt(q, jacobian)"
            )
        return posture.adopt(np.asarray(q, dtype=float).reshape(10).copy(), jacobian)

    @staticmethod
    def from_model(model: Any, q: Any) -> PostureKinematics:
        _warn("Kinematics.from_model")
        return model.single_kinematics().at(np.asarray(q, dtype=float).reshape(10).copy())

    @staticmethod
    def from_configuration(configuration: Any, site: str = "hand", model: Any = None) -> Any:
        _warn("Kinematics.from_configuration")
        if model is None:
            raise TaskDefinitionError(
                "Kinematics.from_configuration needs model=...: use "
                "model.single_kinematics().at(configuration.q)"
            )
        return model.single_kinematics().at(np.array(configuration.q, dtype=float))
