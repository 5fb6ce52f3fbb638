"""Which methods to evaluate: names, options and labels."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from rhubm_qp.exceptions import RhubmError

#: Methods compared by default (the dissertation's LN and WLN_CWM, and its QP twin).
DEFAULT_METHODS: tuple[str, ...] = ("ln", "wln_cwm", "qp_cwm")
KNOWN_METHODS: tuple[str, ...] = ("ln", "wln", "wln_cwm", "qp", "qp_wln", "qp_cwm")


@dataclass(frozen=True)
class MethodSpec:
    """A method to evaluate: a label for the tables, the method name and its options.

    ``MethodSpec.parse("qp_cwm:solver=osqp,A=2")`` gives label ``qp_cwm[solver=osqp,A=2]``.
    """

    label: str
    method: str
    options: tuple[tuple[str, Any], ...] = ()

    @classmethod
    def parse(cls, text: str) -> MethodSpec:
        name, _, opts = text.strip().partition(":")
        name = name.strip()
        if name not in KNOWN_METHODS:
            raise RhubmError(f"unknown method {name!r}; expected one of {list(KNOWN_METHODS)}")
        options: list[tuple[str, Any]] = []
        for item in filter(None, (o.strip() for o in opts.split(";" if ";" in opts else ","))):
            key, eq, value = item.partition("=")
            if not eq:
                raise RhubmError(f"method option {item!r} is not key=value (in {text!r})")
            options.append((key.strip(), _parse_value(value.strip())))
        label = name if not options else f"{name}[{','.join(f'{k}={v}' for k, v in options)}]"
        return cls(label, name, tuple(options))


def _parse_value(value: str) -> Any:
    for cast in (int, float):
        try:
            return cast(value)
        except ValueError:
            pass
    return {"true": True, "false": False}.get(value.lower(), value)


def parse_methods(methods: str | Sequence[str | MethodSpec] | None) -> list[MethodSpec]:
    """Method specs from ``"ln,wln_cwm,qp_cwm"``, a list of names/specs, or None (defaults).

    In a comma-separated string, options go after a colon and are separated by semicolons:
    ``"ln,qp_cwm:solver=osqp;A=2"``.
    """
    if methods is None:
        items: Sequence[str | MethodSpec] = DEFAULT_METHODS
    elif isinstance(methods, str):
        # commas separate methods; options after a colon use semicolons (MethodSpec.parse)
        items = [m for m in methods.split(",") if m.strip()]
    else:
        items = methods
    specs = [m if isinstance(m, MethodSpec) else MethodSpec.parse(m) for m in items]
    labels = [s.label for s in specs]
    if len(set(labels)) != len(labels):
        raise RhubmError(f"a method is listed twice: {labels}")
    if not specs:
        raise RhubmError("no method to evaluate")
    return specs
