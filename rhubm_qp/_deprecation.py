"""Deprecated aliases: old import paths kept for one release, with a DeprecationWarning."""

from __future__ import annotations

import warnings
from typing import Any


def warn_moved(old: str, new: str, stacklevel: int = 3) -> None:
    """Warn that ``old`` (a dotted name) is deprecated in favour of ``new``."""
    warnings.warn(
        f"{old} is deprecated and will be removed in the next release; use {new}",
        DeprecationWarning,
        stacklevel=stacklevel,
    )


def moved(module: str, name: str, target: Any, new: str) -> Any:
    """``target`` (the object now at ``new``), warning that ``module.name`` moved there."""
    warn_moved(f"{module}.{name}", new, stacklevel=4)
    return target


def takes_state(function: Any, arguments: int) -> bool:
    """Whether ``function`` (a method, ``self`` first) takes a ``state`` after its first
    ``arguments`` arguments (by name, or as one more positional/variadic argument)."""
    import inspect

    try:
        parameters = list(inspect.signature(function).parameters.values())[1:]
    except (TypeError, ValueError):
        return True
    if any(p.name == "state" or p.kind is p.VAR_POSITIONAL for p in parameters):
        return True
    positional = [p for p in parameters if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    return len(positional) > arguments


def drop_state(cls: Any, name: str, arguments: int) -> None:
    """Make ``cls.name`` (defined without the ``state`` argument, the former signature) accept
    and ignore it, with a DeprecationWarning when the class is defined."""
    function = cls.__dict__.get(name)
    if function is None or takes_state(function, arguments):
        return
    warnings.warn(
        f"{cls.__name__}.{name} takes no state argument: that signature is deprecated; add "
        f"state=None (the step's rhubm_qp.ik.StepState)",
        DeprecationWarning,
        stacklevel=4,
    )

    def adapted(self: Any, *args: Any, state: Any = None) -> Any:
        if len(args) > arguments:
            args = args[:arguments]
        return function(self, *args)

    adapted.__name__ = name
    adapted.__doc__ = function.__doc__
    setattr(cls, name, adapted)
