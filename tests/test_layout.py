"""The package's layout promises: concepts as folders (at most 12 entries at the top), no
deprecated alias left, no import circle (lazy imports included), no private name used across
packages, ``import rhubm_qp`` stays light, the layers hold (annotations included)."""

from __future__ import annotations

import ast
import importlib
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import rhubm_qp
from rhubm_qp import ik

PACKAGE = Path(rhubm_qp.__file__).resolve().parent

#: What ``ls rhubm_qp`` shows besides __init__.py and py.typed (docs/internals.md draws it).
TOP_LEVEL = {
    "_plumbing",
    "body",
    "cli",
    "criteria",
    "datasets",
    "evaluate",
    "exceptions.py",
    "ik",
    "limits",
    "prediction",
    "prior",
    "tasks",
}

#: The deprecated aliases removed in 0.1.0 (never released with them).
REMOVED = [
    "rhubm_qp.qp",  # relayout: keep
    "rhubm_qp.qp.solve",  # relayout: keep
    "rhubm_qp.methods",  # relayout: keep
    "rhubm_qp.steps",  # relayout: keep
    "rhubm_qp.track_result",  # relayout: keep
    "rhubm_qp.closed_form",  # relayout: keep (its math is rhubm_qp.ik.least_norm now)
    "rhubm_qp.closed_form.method",  # relayout: keep
    "rhubm_qp._deprecation",  # relayout: keep
    "rhubm_qp.tasks._deprecated",  # relayout: keep
]


def test_the_top_level_shows_the_concepts():
    entries = {p.name for p in PACKAGE.iterdir() if p.name != "__pycache__"}
    entries -= {"__init__.py", "py.typed", "data"}  # data/: shipped files (marker sets)
    assert entries == TOP_LEVEL
    assert len(entries) <= 12


@pytest.mark.parametrize("module", REMOVED)
def test_the_deprecated_aliases_are_gone(module):
    with pytest.raises(ModuleNotFoundError):
        importlib.import_module(module)


def test_top_level_names():
    """rhubm_qp.track is the function (no module of that name is left); the package's
    top-level names are unchanged."""
    assert rhubm_qp.track is ik.track and callable(rhubm_qp.track)
    assert not (PACKAGE / "track.py").exists()
    for name in ("JOINT_NAMES", "JointRanges", "RhubmError", "Subject", "TrackResult"):
        assert hasattr(rhubm_qp, name)
    from rhubm_qp.body import joints, model
    from rhubm_qp.criteria import weights

    assert rhubm_qp.link_weights is weights.link_weights
    assert rhubm_qp.JOINT_NAMES is model.JOINT_NAMES is joints.JOINT_NAMES
    assert ik.StepState is importlib.import_module("rhubm_qp.criteria.step_state").StepState


def test_a_term_without_the_state_argument_is_refused_by_python(model):
    """The former signatures (no ``state``) are no longer adapted: Python's own TypeError."""
    from rhubm_qp.tasks import Task

    class Old(Task):
        def error_and_jacobian(self, kinematics):
            return np.zeros(1), kinematics.jacobian[:1]

    kinematics = model.single_kinematics().at(0.5 * (model.lower + model.upper))
    with pytest.raises(TypeError):
        Old().objective(kinematics, ik.StepState())


def test_old_criterion_override_still_works(model):
    """A criterion overriding _value_single still works, warned (the criteria's own
    deprecation, not an alias module)."""
    from rhubm_qp.criteria import LM, Criterion

    with pytest.warns(DeprecationWarning, match="_value_single is deprecated"):

        class OldCriterion(Criterion):
            name = "old"

            def evaluate(self, model, q, context):
                return LM.evaluate(model, q, context)

            def _value_single(self, model, kinematics, context):
                return 42.0

    kinematics = model.single_kinematics().at(0.5 * (model.lower + model.upper))
    assert OldCriterion().value_at(model, kinematics) == 42.0


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        relative = path.relative_to(PACKAGE.parent).with_suffix("")
        out[".".join(relative.parts).removesuffix(".__init__")] = path
    return out


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    inside: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for child in node.body:
                inside.update(id(sub) for sub in ast.walk(child))
    return inside


def import_graph(type_checking: bool) -> dict[str, set[str]]:
    """Module -> the package modules it imports, from every import statement (in functions
    too); with ``type_checking`` also those under ``if TYPE_CHECKING:``. ``from a import b``
    is an import of ``a.b`` when that is a module, else of ``a`` (as grimp counts them)."""
    modules = _modules()
    graph: dict[str, set[str]] = {name: set() for name in modules}
    for name, path in modules.items():
        tree = ast.parse(path.read_text())
        skip = set() if type_checking else _type_checking_nodes(tree)
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in ast.walk(tree):
            if id(node) in skip:
                continue
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    parts = package.split(".")
                    parts = parts[: len(parts) - node.level + 1]
                    base = ".".join([*parts, *([node.module] if node.module else [])])
                targets = [
                    f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base
                    for a in node.names
                ]
            for target in targets:
                while target and target not in modules:
                    target = target.rpartition(".")[0]
                if target and target != name:
                    graph[name].add(target)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []
    sys.setrecursionlimit(max(10000, sys.getrecursionlimit()))

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        for nxt in graph[node]:
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return found


def test_the_cycle_finder_finds_a_cycle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


@pytest.mark.parametrize("type_checking", [False, True], ids=["runtime", "with-annotations"])
def test_no_import_cycles(type_checking):
    """No two modules import each other, directly or not, through any import statement
    (the lazy ones inside functions included; with the annotation-only ones too)."""
    graph = import_graph(type_checking)
    assert sum(map(len, graph.values())) > 500  # the graph is read, not empty
    assert cycles(graph) == []


def test_annotation_imports_count_for_the_layers():
    """lint-imports reads the ``if TYPE_CHECKING:`` imports too: an annotation naming a layer
    above is a back-reference (test_layers_contract_holds then fails on it)."""
    config = (PACKAGE.parent / "pyproject.toml").read_text()
    assert re.search(r"^exclude_type_checking_imports = false$", config, re.MULTILINE)


def _package_of(module: str) -> str:
    parts = module.split(".")
    return ".".join(parts[:2])


def test_no_private_name_crosses_a_package():
    """``from rhubm_qp.x import _name`` only within rhubm_qp.x; and no ``model._...``."""
    offenders = []
    for path in sorted(PACKAGE.rglob("*.py")):
        relative = path.relative_to(PACKAGE.parent).with_suffix("")
        module = ".".join(relative.parts).removesuffix(".__init__")
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                private = [
                    a.name
                    for a in node.names
                    if a.name.startswith("_") and not a.name.startswith("__")  # not __version__
                ]
                if private and node.module.startswith("rhubm_qp"):
                    if _package_of(node.module) != _package_of(module):
                        offenders.append(f"{module}: from {node.module} import {private}")
            if isinstance(node, ast.Attribute) and node.attr.startswith("_"):
                if not node.attr.startswith("__") and isinstance(node.value, ast.Name):
                    if node.value.id in ("model", "kinematics", "criterion", "geometry"):
                        offenders.append(f"{module}: {node.value.id}.{node.attr}")
    assert not offenders, offenders


def test_import_stays_light():
    """``import rhubm_qp`` loads no mink, MuJoCo, qpsolvers, scipy, matplotlib or numba (the
    kernels import it at their first call)."""
    code = (
        "import sys, rhubm_qp; "
        "print(sorted(m for m in ('mink', 'mujoco', 'qpsolvers', 'scipy', 'matplotlib', 'numba', "
        "'rhubm_qp.tasks', 'rhubm_qp.ik.qp') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_no_internal_use_of_deprecated_names():
    """The package itself never goes through a deprecated name (a warning would show)."""
    code = (
        "import warnings; warnings.simplefilter('error', DeprecationWarning); "
        "import rhubm_qp, rhubm_qp.ik, rhubm_qp.evaluate, rhubm_qp.evaluate.report, "
        "rhubm_qp.evaluate.analysis, rhubm_qp.datasets, rhubm_qp.cli; "
        "from rhubm_qp.ik import QPMethod, get_method; get_method('qp_cwm')"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_layers_contract_holds():
    """``lint-imports`` (the contracts of pyproject.toml) passes, as in .ci/run."""
    executable = Path(sys.executable).with_name("lint-imports")
    if not executable.exists():
        pytest.skip("import-linter is not installed beside this Python")
    run = subprocess.run(
        [str(executable), "--no-cache"], cwd=PACKAGE.parent, capture_output=True, text=True
    )
    assert run.returncode == 0, run.stdout[-2000:]
    assert "5 kept, 0 broken" in run.stdout


def test_every_exception_lives_in_exceptions_py():
    """No exception class is defined outside rhubm_qp/exceptions.py."""
    import rhubm_qp.exceptions as exceptions

    ours = {n for n, v in vars(exceptions).items() if isinstance(v, type)}
    defined_elsewhere = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if path.name == "exceptions.py" and path.parent == PACKAGE:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ClassDef):
                bases = {getattr(b, "id", getattr(b, "attr", "")) for b in node.bases}
                if bases & (ours | {"Exception", "ValueError", "RuntimeError", "LookupError"}):
                    defined_elsewhere.append(f"{path.relative_to(PACKAGE)}: {node.name}")
    assert not defined_elsewhere, defined_elsewhere
