"""The package's layout promises: the old public names still work (deprecated, warned), no
private name is used across packages, ``import rhubm_qp`` stays light, the layers hold."""

from __future__ import annotations

import ast
import importlib
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import rhubm_qp
from rhubm_qp import ik

PACKAGE = Path(rhubm_qp.__file__).resolve().parent

#: (old module, name, the object it must be now)
MOVED = [
    ("rhubm_qp.track", "TrackResult", ik.TrackResult),
    ("rhubm_qp.track", "track", ik.track),
    ("rhubm_qp.track_result", "TrackResult", ik.TrackResult),
    ("rhubm_qp.steps", "StepState", ik.StepState),
    ("rhubm_qp.steps", "StepResult", ik.StepResult),
    ("rhubm_qp.steps", "StepMethod", ik.StepMethod),
    ("rhubm_qp.methods", "get_method", ik.get_method),
    ("rhubm_qp.methods", "METHOD_NAMES", ik.METHOD_NAMES),
    ("rhubm_qp.closed_form", "LN", ik.LN),
    ("rhubm_qp.closed_form", "WLN", ik.WLN),
    ("rhubm_qp.closed_form", "WLNCWM", ik.WLNCWM),
    ("rhubm_qp.closed_form", "StepState", ik.StepState),
    ("rhubm_qp.closed_form.method", "WLNCWM", ik.WLNCWM),
    ("rhubm_qp.qp", "build_ik", ik.build_ik),
    ("rhubm_qp.qp", "solve_ik", ik.solve_ik),
    ("rhubm_qp.qp", "SOLVER_TOLERANCES", ik.SOLVER_TOLERANCES),
    ("rhubm_qp.qp", "available_solvers", ik.available_solvers),
    ("rhubm_qp.qp.solve", "build_ik", ik.build_ik),
]


@pytest.mark.parametrize(("module", "name", "now"), MOVED, ids=[f"{m}.{n}" for m, n, _ in MOVED])
def test_moved_names_keep_working_with_a_warning(module, name, now):
    with pytest.warns(DeprecationWarning, match=rf"\.{name} is deprecated"):
        assert getattr(importlib.import_module(module), name) is now


def test_readme_names_keep_working():
    """rhubm_qp.track stays the function; the former QPMethod signature still builds the
    same method as its recipe; the package's top-level names are unchanged."""
    assert rhubm_qp.track is ik.track and callable(rhubm_qp.track)
    with pytest.warns(DeprecationWarning):
        from rhubm_qp.track import TrackResult
    assert TrackResult is ik.TrackResult and rhubm_qp.track is ik.track
    for name in ("JOINT_NAMES", "JointRanges", "RhubmError", "Subject", "TrackResult"):
        assert hasattr(rhubm_qp, name)
    assert rhubm_qp.link_weights is rhubm_qp.weights.link_weights
    assert rhubm_qp.JOINT_NAMES is rhubm_qp.model.JOINT_NAMES is rhubm_qp.joints.JOINT_NAMES
    model = rhubm_qp.UpperBodyModel(rhubm_qp.Subject(height=1.75, mass=70.0))
    with pytest.warns(DeprecationWarning):
        from rhubm_qp.qp import QPMethod
    with pytest.warns(DeprecationWarning):
        from rhubm_qp.methods import get_method
    legacy = QPMethod("cwm", solver="daqp", A=2.0)
    assert isinstance(legacy, ik.QPMethod) and legacy.name == "qp_cwm" and legacy.A == 2.0
    q = 0.5 * (model.lower + model.upper)
    error6 = np.r_[0.003, -0.002, 0.001, 0.01, 0.0, -0.01]
    state = ik.StepState(q_prev=q - 0.01)
    np.testing.assert_array_equal(
        legacy.step(model, q, error6, state).dq,
        get_method("qp_cwm", A=2.0).step(model, q, error6, state).dq,
    )


def test_old_term_signatures_keep_working(model):
    """A user's Task/Limit written for the former signatures (no state argument) and a
    criterion overriding _value_single still work, warned; so does tasks.Kinematics."""
    from rhubm_qp.criteria import LM, Criterion
    from rhubm_qp.limits import Constraint, Limit
    from rhubm_qp.tasks import Task

    with pytest.warns(DeprecationWarning, match="takes no state argument"):

        class Old(Task):
            def error_and_jacobian(self, kinematics):
                return np.zeros(1), kinematics.jacobian[:1]

    with pytest.warns(DeprecationWarning, match="takes no state argument"):

        class OldLimit(Limit):
            def inequalities(self, kinematics, dt):
                return Constraint(G=np.zeros((1, 10)), h=np.ones(1))

    with pytest.warns(DeprecationWarning, match="_value_single is deprecated"):

        class OldCriterion(Criterion):
            name = "old"

            def evaluate(self, model, q, context):
                return LM.evaluate(model, q, context)

            def _value_single(self, model, kinematics, context):
                return 42.0

    q = 0.5 * (model.lower + model.upper)
    kinematics = model.single_kinematics().at(q)
    assert Old().objective(kinematics, ik.StepState()).H.shape == (10, 10)
    assert OldLimit().inequalities(kinematics, 1.0, ik.StepState()).h[0] == 1.0
    assert OldCriterion().value_at(model, kinematics) == 42.0
    with pytest.warns(DeprecationWarning, match="tasks.Kinematics"):
        from rhubm_qp.tasks import Kinematics

        record = Kinematics.from_model(model, q)
    np.testing.assert_array_equal(record.jacobian, model.jacobian(q))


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
    """``import rhubm_qp`` loads no mink, MuJoCo, qpsolvers, scipy or matplotlib."""
    code = (
        "import sys, rhubm_qp; "
        "print(sorted(m for m in ('mink', 'mujoco', 'qpsolvers', 'scipy', 'matplotlib', "
        "'rhubm_qp.tasks', 'rhubm_qp.ik.qp') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_no_internal_use_of_deprecated_names():
    """The package itself never goes through a deprecated alias (a warning would show)."""
    code = (
        "import warnings; warnings.simplefilter('error', DeprecationWarning); "
        "import rhubm_qp, rhubm_qp.ik, rhubm_qp.evaluate, rhubm_qp.report, rhubm_qp.analysis, "
        "rhubm_qp.datasets, rhubm_qp.cli; from rhubm_qp.ik import QPMethod, get_method; "
        "get_method('qp_cwm')"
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
    assert "2 kept, 0 broken" in run.stdout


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
