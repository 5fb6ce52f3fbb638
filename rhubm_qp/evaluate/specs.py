"""Which methods to evaluate: names or ``module:recipe`` references, options and labels."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from rhubm_qp.exceptions import MethodError, RhubmError

#: Methods compared by default (the dissertation's LN and WLN_CWM, and its QP twin).
DEFAULT_METHODS: tuple[str, ...] = ("ln", "wln_cwm", "qp_cwm")
#: The built-in method names (:data:`rhubm_qp.ik.METHOD_NAMES`); any registered name or
#: ``module.path:recipe`` is accepted too.
KNOWN_METHODS: tuple[str, ...] = ("ln", "wln", "wln_cwm", "qp", "qp_wln", "qp_cwm")


#: Method options that the evaluation consumes itself, not the method's recipe: ``schedules``
#: (a folder of phase schedules for this method, :mod:`rhubm_qp.evaluate.schedules`),
#: ``protocol`` and ``protocol_prior`` (what the method is given, :mod:`rhubm_qp.evaluate.
#: protocols`).
EVALUATION_OPTIONS = frozenset({"schedules", "protocol", "protocol_prior"})


@dataclass(frozen=True)
class MethodSpec:
    """A method to evaluate: a label for the tables, the method to build, its options.

    ``MethodSpec.parse("qp_cwm:solver=osqp;A=2")`` gives label ``qp_cwm[solver=osqp,A=2]``,
    method ``qp_cwm`` and options ``(("solver", "osqp"), ("A", 2.0))``: the text of
    :mod:`rhubm_qp.ik.registry` (``name[:options]`` or ``module.path:recipe[:options]``), its
    options converted to the types the recipe declares. Parsing resolves the recipe (importing
    its module) and checks the options, so a bad method fails before any trial.

    Attributes:
        label: The name in the tables (``rms.csv`` ``method`` column, figures, summary).
        method: What :func:`rhubm_qp.ik.get_method` builds: a name or ``module:recipe`` (for a
            recipe registered at run time whose function is importable, its ``module:function``,
            so worker processes find it too).
        options: The recipe's options, ``(key, value)`` pairs.
    """

    label: str
    method: str
    options: tuple[tuple[str, Any], ...] = ()

    @classmethod
    def parse(cls, text: str) -> MethodSpec:
        from rhubm_qp.ik.registry import (
            parse_method_text,
            portable_reference,
            resolve_recipe,
            typed_options,
        )

        parsed = parse_method_text(text)
        name, recipe = resolve_recipe(parsed.method)
        # options of the evaluation (a schedules folder per method) are not the recipe's
        own = {k: v for k, v in parsed.options if k not in EVALUATION_OPTIONS}
        typed = {**dict(parsed.options), **typed_options(name, recipe, own)}
        options = tuple((key, typed[key]) for key, _ in parsed.options)
        shown = ",".join(f"{k}={v}" for k, v in parsed.options)
        label = name if not options else f"{name}[{shown}]"
        return cls(label, portable_reference(parsed.method), options)


def parse_methods(methods: str | Sequence[str | MethodSpec] | None) -> list[MethodSpec]:
    """Method specs from ``"ln,wln_cwm,qp_cwm"``, a list of texts/specs, or None (defaults).

    In a comma-separated string, options go after a colon and are separated by semicolons:
    ``"ln,qp_cwm:solver=osqp;A=2,mypkg.mod:recipe:clearance=0.1"``.

    Raises:
        MethodError: An unknown method or option, or an option value that does not convert
            (a :class:`~rhubm_qp.exceptions.RhubmError`).
        RhubmError: A method listed twice, or none.
    """
    if methods is None:
        items: Sequence[str | MethodSpec] = DEFAULT_METHODS
    elif isinstance(methods, str):
        # commas separate methods; options after a colon use semicolons (MethodSpec.parse)
        items = [m for m in methods.split(",") if m.strip()]
    elif isinstance(methods, MethodSpec):
        items = [methods]
    elif isinstance(methods, Sequence):
        items = methods
    else:
        raise MethodError(
            f"methods: expected names ('ln,qp_cwm'), a list of names or MethodSpecs, got "
            f"{type(methods).__name__}"
        )
    specs = []
    for item in items:
        if isinstance(item, MethodSpec):
            specs.append(item)
        elif isinstance(item, str):
            specs.append(MethodSpec.parse(item))
        else:
            raise MethodError(
                f"method: expected a name, module:recipe text or a MethodSpec, got "
                f"{type(item).__name__}"
            )
    labels = [s.label for s in specs]
    if len(set(labels)) != len(labels):
        raise RhubmError(f"a method is listed twice: {labels}")
    if not specs:
        raise RhubmError("no method to evaluate")
    return specs


def parse_sides(sides: str | Iterable[str] | None, present: Sequence[str]) -> list[str]:
    """The sides asked for (``"R,L"`` or a list), checked; None: every side present."""
    if sides is None:
        return list(present)
    items = sides.split(",") if isinstance(sides, str) else list(sides)
    out = [s.strip().upper() for s in items if s.strip()]
    bad = [s for s in out if s not in ("R", "L")]
    if bad or not out:
        raise RhubmError(f"sides: expected R, L or R,L, got {sides!r}")
    absent = [s for s in out if s not in present]
    if absent:
        raise RhubmError(
            f"sides: no {'/'.join(absent)} trials in the data (present: {','.join(present)})"
        )
    return list(dict.fromkeys(out))
