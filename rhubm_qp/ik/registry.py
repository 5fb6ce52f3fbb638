"""The one registry of step methods: names and ``module:recipe`` references to recipes.

A **recipe** is a plain function ``recipe(**options) -> StepMethod`` (a closed-form method, a
:class:`~rhubm_qp.ik.QPMethod` of any tasks and limits, or your own object with ``name``,
``uses_criterion``, ``hard_limits`` and ``step``). The built-in names (``ln``, ``wln``,
``wln_cwm``, ``qp``, ``qp_wln``, ``qp_cwm``: :mod:`rhubm_qp.ik.recipes`; ``qp_human``,
``wln_human``, ``lookup``: :mod:`rhubm_qp.ik.human`) are registered here;
:func:`register_method` adds yours, and any recipe importable as ``module.path:function``
needs no registration at all.

**Method text** (``rhubm_qp.track(method=...)``, ``evaluate(methods=...)``, ``--methods``)::

    name                          ln, qp_cwm (case-insensitive; "wln-cwm" works too)
    name:options                  qp_cwm:solver=osqp;A=2
    module.path:recipe            mypkg.mymod:my_recipe
    module.path:recipe:options    mypkg.mymod:my_recipe:clearance=0.1;solver=osqp

Options are ``key=value`` items separated by semicolons (a comma also works inside one method's
text when no semicolon is used; in a comma-separated list of methods use semicolons). The part
after the last colon is options exactly when it contains ``=`` (or is empty), so a
registered name never needs a colon and ``a.b:c`` is always a module recipe: the syntax is
unambiguous.

**Typed options.** A value given as text is converted to the type its recipe's signature
declares (the annotation, or the type of the default where there is none): numbers,
integers, ``str``, ``Literal[...]`` choices, ``None`` (``none``/``null``) and unions of these;
booleans accept exactly ``true``/``false``/``yes``/``no``/``1``/``0`` (any case) and refuse
anything else. An unknown option, a value that does not convert, or one the recipe refuses
(a negative ``A``, say) raises :class:`~rhubm_qp.exceptions.MethodError` naming the method,
the option and what was expected, when the method is built: before any trial or step.
"""

from __future__ import annotations

import importlib
import inspect
import re
import types
import typing
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Literal, Union

from rhubm_qp.exceptions import MethodError, RhubmError
from rhubm_qp.ik.human import HUMAN
from rhubm_qp.ik.recipes import BUILTIN
from rhubm_qp.ik.state import StepMethod

__all__ = [
    "METHOD_NAMES",
    "MethodText",
    "Recipe",
    "get_method",
    "method_names",
    "parse_method_text",
    "register_method",
    "resolve_recipe",
]

Recipe = Callable[..., Any]

_REGISTRY: dict[str, Recipe] = {**BUILTIN, **HUMAN}
#: The built-in method names (``method_names()`` lists those registered since too).
METHOD_NAMES: tuple[str, ...] = tuple(_REGISTRY)

_NAME = re.compile(r"^[a-z][a-z0-9_]*$")
_IDENTIFIER = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_MODULE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$")
_TRUE = frozenset({"true", "yes", "1"})
_FALSE = frozenset({"false", "no", "0"})
_NONE = frozenset({"none", "null"})


def _key(name: str) -> str:
    return name.strip().lower().replace("-", "_")


def register_method(name: str, recipe: Recipe, *, replace: bool = False) -> None:
    """Register ``recipe`` (a function ``recipe(**options) -> StepMethod``) under ``name``.

    The name is then usable wherever a method is named: ``rhubm_qp.track(method=name)``,
    ``evaluate(methods="name:opt=1")``, the CLI in this process. (Worker processes of an
    evaluation re-import the recipe from its module when it is importable, i.e. defined at the
    top level of a module; a recipe importable as ``module:function`` needs no registration.)

    Args:
        name: Lower-case letters, digits and ``_``, starting with a letter.
        recipe: The function.
        replace: Replace an existing registration (the built-in names included).

    Raises:
        MethodError: A bad name, a recipe that is not callable, or a name taken.
    """
    key = _key(name)
    if not _NAME.match(key):
        raise MethodError(
            f"method name {name!r}: expected lower-case letters, digits and _ (starting with a "
            "letter)"
        )
    if not callable(recipe):
        raise MethodError(f"recipe for {name!r}: expected a function, got {type(recipe).__name__}")
    if key in _REGISTRY and not replace and _REGISTRY[key] is not recipe:
        raise MethodError(f"method {key!r} is already registered (pass replace=True to replace it)")
    _REGISTRY[key] = recipe


def method_names() -> tuple[str, ...]:
    """Every registered method name (the built-in ones first)."""
    return tuple(_REGISTRY)


# ---------------------------------------------------------------------------- method text
@dataclass(frozen=True)
class MethodText:
    """A method's text, split: ``method`` (a name or ``module:recipe``) and its options as
    ``(key, text)`` pairs, in order."""

    method: str
    options: tuple[tuple[str, str], ...] = ()


def parse_method_text(text: str) -> MethodText:
    """Split ``name[:options]`` or ``module.path:recipe[:options]`` (module docstring).

    Raises:
        MethodError: More than two colons, an option that is not ``key=value``, an empty name.
    """
    if not isinstance(text, str):
        raise MethodError(f"method: expected text, got {type(text).__name__}")
    parts = [part.strip() for part in text.strip().split(":")]
    options_text = ""
    if len(parts) > 1 and ("=" in parts[-1] or parts[-1] == ""):
        options_text = parts.pop()
    if len(parts) > 2 or not all(parts):
        raise MethodError(
            f"method {text!r}: expected name[:key=value;...] or module.path:recipe[:key=value;...]"
        )
    method = parts[0] if len(parts) == 1 else f"{parts[0]}:{parts[1]}"
    separator = ";" if ";" in options_text else ","
    options: list[tuple[str, str]] = []
    for item in filter(None, (o.strip() for o in options_text.split(separator))):
        key, eq, value = item.partition("=")
        if not eq or not key.strip():
            raise MethodError(f"option {item!r} is not key=value", method=method)
        options.append((key.strip(), value.strip()))
    return MethodText(method, tuple(options))


def resolve_recipe(method: str) -> tuple[str, Recipe]:
    """``(label, recipe)`` for a registered name or a ``module.path:recipe`` reference.

    Raises:
        MethodError: An unknown name, a module that cannot be imported, a missing or
            non-callable recipe.
    """
    if ":" not in method:
        key = _key(method)
        recipe = _REGISTRY.get(key)
        if recipe is None:
            raise MethodError(
                f"unknown method {method!r}; expected one of: {', '.join(_REGISTRY)}, or a "
                "recipe as module.path:function"
            )
        return key, recipe
    module_name, _, function = (part.strip() for part in method.partition(":"))
    if not (_MODULE.match(module_name) and _IDENTIFIER.match(function)):
        raise MethodError(
            f"method {method!r}: expected module.path:function (a dotted module path and a "
            "function name)"
        )
    label = f"{module_name}:{function}"
    if _key(module_name) in _REGISTRY:
        raise MethodError(
            f"{module_name!r} is a method name; its options are key=value "
            f"(e.g. {module_name}:{function}=...)",
            method=label,
        )
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        raise MethodError(
            f"cannot import module {module_name!r} ({exc}); is it on the Python path?",
            method=label,
        ) from None
    except Exception as exc:  # the user's module failed while importing: say so, with the cause
        raise MethodError(
            f"importing module {module_name!r} failed: {type(exc).__name__}: {exc}", method=label
        ) from exc
    recipe = getattr(module, function, None)
    if recipe is None:
        raise MethodError(f"module {module_name!r} has no {function!r}", method=label)
    if not callable(recipe):
        raise MethodError(
            f"{function!r} of {module_name!r} is a {type(recipe).__name__}, not a recipe function",
            method=label,
        )
    return label, recipe


def portable_reference(method: str) -> str:
    """A reference to ``method`` that a fresh process resolves to the same recipe: the
    name itself for built-in and ``module:recipe`` methods, ``module:function`` for a recipe
    registered at run time whose function is importable."""
    label, recipe = resolve_recipe(method)
    if ":" in label or label in BUILTIN:
        return label
    module = getattr(recipe, "__module__", None)
    qualname = getattr(recipe, "__qualname__", "")
    if module and module != "__main__" and _IDENTIFIER.match(qualname):
        return f"{module}:{qualname}"
    return label


# ------------------------------------------------------------------------ typed options
def _hints(recipe: Recipe) -> dict[str, Any]:
    """The recipe's resolved annotations; where some cannot be resolved (names imported only
    for type checking), those that can, one by one (the others fall back to the default's
    type)."""
    try:
        return typing.get_type_hints(recipe)
    except Exception:
        pass
    out: dict[str, Any] = {}
    namespace = getattr(recipe, "__globals__", {})
    for name, annotation in getattr(recipe, "__annotations__", {}).items():
        if name == "return":
            continue
        if isinstance(annotation, str):
            try:  # what typing.get_type_hints does, one annotation at a time
                annotation = eval(annotation, dict(namespace))
            except Exception:
                continue
        out[name] = annotation
    return out


def recipe_options(recipe: Recipe) -> tuple[dict[str, inspect.Parameter], bool]:
    """The recipe's keyword options by name, and whether it takes any (``**options``)."""
    try:
        parameters = inspect.signature(recipe).parameters
    except (TypeError, ValueError):
        return {}, True
    named = {
        name: p
        for name, p in parameters.items()
        if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)
    }
    any_more = any(p.kind is p.VAR_KEYWORD for p in parameters.values())
    return named, any_more


_SIGNATURES: dict[Any, tuple[dict[str, inspect.Parameter], bool, dict[str, Any]]] = {}


def _signature(recipe: Recipe) -> tuple[dict[str, inspect.Parameter], bool, dict[str, Any]]:
    """:func:`recipe_options` and the resolved annotations of a recipe, read once per recipe."""
    try:
        cached = _SIGNATURES.get(recipe)
    except TypeError:  # an unhashable callable: read every time
        return (*recipe_options(recipe), _hints(recipe))
    if cached is None:
        cached = _SIGNATURES[recipe] = (*recipe_options(recipe), _hints(recipe))
    return cached


class _Refused:
    """What :func:`_convert` returns for a text that does not convert: what was expected."""

    __slots__ = ("expected",)

    def __init__(self, expected: str) -> None:
        self.expected = expected


def _describe(annotation: Any) -> str:
    origin = typing.get_origin(annotation)
    if annotation is bool:
        return "true/false/yes/no/1/0"
    if annotation is int:
        return "an integer"
    if annotation is float:
        return "a number"
    if annotation is str:
        return "text"
    if annotation is type(None):
        return "none"
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in typing.get_args(annotation))
    if origin in (Union, types.UnionType):
        return " or ".join(_describe(a) for a in typing.get_args(annotation))
    return getattr(annotation, "__name__", str(annotation))


def _convert(text: str, annotation: Any) -> Any:
    """``text`` as a value of ``annotation`` (the types of the module docstring), or a
    :class:`_Refused` saying what was expected."""
    word = text.strip().lower()
    if annotation is Any or annotation is inspect.Parameter.empty or annotation is str:
        return text
    if annotation is bool:
        if word in _TRUE or word in _FALSE:
            return word in _TRUE
        return _Refused(_describe(bool))
    if annotation in (int, float):
        try:
            return annotation(text)
        except ValueError:
            return _Refused(_describe(annotation))
    if annotation is type(None):
        return None if word in _NONE else _Refused("none")
    origin = typing.get_origin(annotation)
    if origin is Literal:
        for choice in typing.get_args(annotation):
            if _convert(text, type(choice)) == choice:
                return choice
        return _Refused(_describe(annotation))
    if origin in (Union, types.UnionType):
        members = list(typing.get_args(annotation))
        if type(None) in members and word in _NONE:
            return None
        order = (bool, int, float)  # the strictest first; text and classes after
        members.sort(key=lambda m: order.index(m) if m in order else len(order))
        for member in members:
            if member is not type(None):
                value = _convert(text, member)
                if not isinstance(value, _Refused):
                    return value
        return _Refused(_describe(annotation))
    return _Refused(f"{_describe(annotation)} (cannot be given as text; set it from Python)")


def typed_options(label: str, recipe: Recipe, options: Mapping[str, Any]) -> dict[str, Any]:
    """``options`` checked against the recipe's signature, text values converted to their
    declared types (module docstring); other values pass unchanged.

    Raises:
        MethodError: An unknown option, or a text value that does not convert.
    """
    if not options:
        return {}  # nothing to check or convert (the recipe's signature is not even read)
    named, any_more, hints = _signature(recipe)
    out: dict[str, Any] = {}
    for option, value in options.items():
        parameter = named.get(option)
        if parameter is None:
            if any_more:
                out[option] = value
                continue
            valid = ", ".join(named) or "none"
            if option == "solver":
                raise MethodError(
                    f"solver={value!r} applies to the QP methods only (options: {valid})",
                    method=label,
                    option=option,
                )
            raise MethodError(
                f"unknown option {option!r} (options: {valid})", method=label, option=option
            )
        if not isinstance(value, str):
            out[option] = value
            continue
        annotation = hints.get(option, parameter.annotation)
        if isinstance(annotation, str) or annotation is inspect.Parameter.empty:
            default = parameter.default
            annotation = type(default) if isinstance(default, bool | int | float | str) else Any
        converted = _convert(value, annotation)
        if isinstance(converted, _Refused):
            raise MethodError(
                f"option {option!r}: expected {converted.expected}, got {value!r}",
                method=label,
                option=option,
                expected=converted.expected,
            )
        out[option] = converted
    return out


# ----------------------------------------------------------------------------- get_method
class _Completed:
    """A method object of the former protocol (``name`` and ``step`` only), with the defaults
    of the attributes the tracker reads (deprecated: declare them)."""

    def __init__(self, method: Any) -> None:
        self.method = method
        self.name = str(getattr(method, "name", type(method).__name__))
        self.uses_criterion = bool(getattr(method, "uses_criterion", True))
        self.hard_limits = bool(getattr(method, "hard_limits", False))

    def step(self, model: Any, q: Any, error6: Any, state: Any) -> Any:
        return self.method.step(model, q, error6, state)

    def __repr__(self) -> str:
        return repr(self.method)


def as_method(method: Any, label: str = "method") -> StepMethod:
    """``method`` if it is a :class:`~rhubm_qp.ik.StepMethod`; an object with only ``name``
    and ``step`` gets the defaults ``uses_criterion=True``, ``hard_limits=False`` (deprecated).

    Raises:
        MethodError: Not a step method.
    """
    declared = ("name", "uses_criterion", "hard_limits", "step")
    if all(hasattr(method, a) for a in declared) and callable(method.step):
        return method  # a StepMethod (checked by attribute: faster than the protocol)
    if callable(getattr(method, "step", None)) and hasattr(method, "name"):
        missing = [a for a in ("uses_criterion", "hard_limits") if not hasattr(method, a)]
        warnings.warn(
            f"step method {method!r} does not declare {', '.join(missing)} (see "
            "rhubm_qp.ik.StepMethod); taking uses_criterion=True, hard_limits=False",
            DeprecationWarning,
            stacklevel=3,
        )
        return _Completed(method)
    raise MethodError(
        f"expected a step method (name, uses_criterion, hard_limits, step(model, q, error6, "
        f"state)), got {type(method).__name__}",
        method=label,
    )


def get_method(method: str | StepMethod, solver: str | None = None, **options: Any) -> StepMethod:
    """The step method for ``method``, built with ``options``; a method object passes through.

    Args:
        method: A registered name (:func:`method_names`), ``module.path:recipe``, either with
            ``:options`` (module docstring), or a method object.
        solver: The QP solver (``"daqp"``, ``"osqp"``, ``"proxqp"``, ``"quadprog"``): the
            ``solver`` option of the QP recipes.
        **options: The recipe's options (Python values, or text converted by its signature).

    Raises:
        MethodError: An unknown method or option, a value that does not convert or that the
            recipe refuses (naming the method, the option and what was expected), options given
            with a method object, or a recipe that returns no step method.
    """
    if not isinstance(method, str):
        if options or solver is not None:
            raise MethodError(
                f"method options/solver given together with a method object {method!r}; "
                "configure the object itself"
            )
        if not callable(getattr(method, "step", None)):
            raise MethodError(
                f"method: expected a name ({', '.join(_REGISTRY)}), module.path:recipe, or an "
                f"object with .name and .step(model, q, error6, state), got "
                f"{type(method).__name__}"
            )
        return as_method(method, repr(method))
    text = parse_method_text(method)
    label, recipe = resolve_recipe(text.method)
    given: dict[str, Any] = dict(text.options)
    for key in given.keys() & options.keys():
        raise MethodError(f"option {key!r} given twice", method=label, option=key)
    given.update(options)
    if solver is not None:
        if "solver" in given:
            raise MethodError("option 'solver' given twice", method=label, option="solver")
        given["solver"] = solver
    typed = typed_options(label, recipe, given)
    try:
        built = recipe(**typed)
    except MethodError as exc:
        raise exc.for_method(label) from None
    except RhubmError as exc:
        raise MethodError(str(exc), method=label) from None
    except (ValueError, TypeError) as exc:  # a user's recipe refusing its options its own way
        raise MethodError(f"{type(exc).__name__}: {exc}", method=label) from exc
    return as_method(built, label)
