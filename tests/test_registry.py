"""The method registry: names and module recipes, typed options, one rule per numeric option,
the composable QPMethod equal to the named twins, the step protocol."""

from __future__ import annotations

import numpy as np
import pytest
from rhubm_testing import random_q

import rhubm_qp
from rhubm_qp.datasets.sample import sample_folder
from rhubm_qp.evaluate import MethodSpec, evaluate
from rhubm_qp.exceptions import MethodError, RhubmError, TrackingError
from rhubm_qp.ik import (
    LN,
    METHOD_NAMES,
    WLNCWM,
    QPMethod,
    Status,
    StepMethod,
    StepState,
    get_method,
    method_names,
    parse_method_text,
    register_method,
)
from rhubm_qp.ik.registry import typed_options
from rhubm_qp.limits import JointPositionLimit
from rhubm_qp.tasks import HandPoseTask, JointWeightTask


def test_method_text_syntax():
    assert parse_method_text("qp_cwm").method == "qp_cwm"
    text = parse_method_text("qp_cwm:solver=osqp;A=2")
    assert text.method == "qp_cwm" and text.options == (("solver", "osqp"), ("A", "2"))
    text = parse_method_text("pkg.mod:recipe")
    assert text.method == "pkg.mod:recipe" and text.options == ()
    text = parse_method_text("pkg.mod:recipe:x=1;flag=yes")
    assert text.method == "pkg.mod:recipe" and text.options == (("x", "1"), ("flag", "yes"))
    assert parse_method_text("mod:recipe:").options == ()  # empty options
    assert parse_method_text("qp_cwm:A=2,B=3").options == (("A", "2"), ("B", "3"))
    for bad in ("a:b:c:d=1", "mod:recipe:x", ":recipe", "ln::A=1"):
        with pytest.raises(MethodError):
            parse_method_text(bad)
    with pytest.raises(MethodError, match="'ln' is a method name; its options are key=value"):
        get_method("ln:damping")  # a module:recipe by the syntax, but surely a typo


def test_names_resolve_and_register():
    assert METHOD_NAMES == (
        "ln",
        "wln",
        "wln_cwm",
        "qp",
        "qp_wln",
        "qp_cwm",
        "qp_human",
        "wln_human",
        "lookup",
    )
    assert set(METHOD_NAMES) <= set(method_names())
    assert isinstance(get_method("LN"), LN) and isinstance(get_method("wln-cwm"), WLNCWM)
    for name in METHOD_NAMES:
        method = get_method(name)
        assert isinstance(method, StepMethod) and method.name == name
        assert isinstance(method.hard_limits, bool) and isinstance(method.uses_criterion, bool)
    assert get_method("qp").hard_limits and not get_method("wln").hard_limits

    def stiff(A: float = 1.0) -> WLNCWM:
        return WLNCWM(A=A, B=0.0)

    register_method("stiff_test", stiff, replace=True)
    assert get_method("stiff_test:A=3").A == 3.0
    with pytest.raises(MethodError, match="already registered"):
        register_method("stiff_test", lambda: LN())
    with pytest.raises(MethodError, match="lower-case"):
        register_method("Not A Name", stiff)
    with pytest.raises(MethodError, match="unknown method 'pinv'"):
        get_method("pinv")
    with pytest.raises(MethodError, match="expected a step method"):
        get_method("builtins:dict")  # importable and callable, but returns no step method
    with pytest.raises(MethodError, match=r"numpy:zeros.*TypeError"):
        get_method("numpy:zeros")  # a function that fails when called as a recipe


def test_typed_options_from_text():
    def recipe(
        a: float = 1.0,
        n: int = 2,
        flag: bool = False,
        mode: str = "x",
        pick: object = None,
        maybe: float | None = None,
    ) -> LN:
        return LN()

    typed = typed_options("r", recipe, {"a": "2.5", "n": "3", "flag": "YES", "maybe": "none"})
    assert typed == {"a": 2.5, "n": 3, "flag": True, "maybe": None}
    assert typed_options("r", recipe, {"maybe": "0.5"}) == {"maybe": 0.5}
    for word, value in (("true", True), ("False", False), ("1", True), ("0", False), ("no", False)):
        assert typed_options("r", recipe, {"flag": word}) == {"flag": value}
    for word in ("y", "on", "2", "", "truth"):
        with pytest.raises(MethodError, match="option 'flag': expected true/false/yes/no/1/0"):
            typed_options("r", recipe, {"flag": word})
    with pytest.raises(MethodError, match=r"option 'n': expected an integer, got '2\.5'"):
        typed_options("r", recipe, {"n": "2.5"})
    with pytest.raises(MethodError, match="unknown option 'b'") as info:
        typed_options("r", recipe, {"b": "1"})
    assert info.value.method == "r" and info.value.option == "b"
    assert typed_options("r", recipe, {"a": 7}) == {"a": 7}  # Python values pass unchanged


def test_builtin_options_typed_and_checked():
    assert get_method("qp_cwm:solver=osqp;A=2").solver == "osqp"
    assert get_method("wln_cwm:numeric=yes").numeric is True
    assert get_method("ln:damping=none").damping is None
    assert get_method("ln:damping=0.01").damping == 0.01
    assert get_method("qp:hand=soft").equalities == "soft"
    with pytest.raises(MethodError, match="option 'hand': expected one of 'hard', 'soft'"):
        get_method("qp:hand=loose")
    with pytest.raises(MethodError, match="option 'fallback': expected true/false"):
        get_method("qp:fallback=maybe")
    with pytest.raises(MethodError, match="solver='osqp' applies to the QP methods only"):
        get_method("wln", solver="osqp")
    with pytest.raises(MethodError, match="unknown option 'A'"):
        get_method("qp_wln:A=2")  # the factors belong to qp_cwm only
    with pytest.raises(MethodError, match="cannot be given as text"):
        get_method("qp_wln:criteria=LM")


@pytest.mark.parametrize(
    ("text", "option"),
    [
        ("wln_cwm:A=-1", "A"),
        ("qp_cwm:A=-1", "A"),
        ("wln_cwm:B=nan", "B"),
        ("qp_cwm:B=nan", "B"),
        ("wln_cwm:k=-0.5", "k"),
        ("qp_cwm:k=-0.5", "k"),
        ("ln:damping=-1", "damping"),
        ("wln:damping=inf", "damping"),
        ("qp:damping=-1", "damping"),
        ("qp:joint_limit_potential=-5", "joint_limit_potential"),
        ("qp_wln:dt=0", "dt"),
        ("qp_cwm:soft_hand_weight=-1", "soft_hand_weight"),
        ("qp:max_joint_velocity=0", "max_joint_velocity"),
    ],
)
def test_one_rule_per_numeric_option(text, option):
    """A closed form and its QP twin refuse the same values with the same message, before any
    step (formerly qp_cwm:A=-1 failed frame by frame and qp:joint_limit_potential=-5 was
    dropped silently)."""
    with pytest.raises(MethodError) as info:
        get_method(text)
    error = info.value
    assert error.method == text.split(":")[0] and error.option == option
    assert f"{option}: expected a finite number" in str(error)
    assert isinstance(error, TrackingError) and isinstance(error, ValueError)


def test_bad_methods_fail_before_any_trial():
    for methods, match in (
        ("ln,qp_cwm:A=-1", "qp_cwm.*A: expected a finite number >= 0"),
        ("ln,qp:joint_limit_potential=-5", "joint_limit_potential"),
        ("ln,qp_cwm:fallback=perhaps", "fallback"),
        ("ln,mystery", "unknown method 'mystery'"),
    ):
        with pytest.raises(MethodError, match=match):
            evaluate(sample_folder(), methods, tasks=["no-such-task"])  # fails before the files
    spec = MethodSpec.parse("qp_cwm:A=2;solver=daqp")
    assert spec.label == "qp_cwm[A=2,solver=daqp]" and dict(spec.options) == {
        "A": 2.0,
        "solver": "daqp",
    }
    with pytest.raises(RhubmError, match="twice"):
        evaluate(sample_folder(), "ln,ln")


def test_composable_qp_equals_the_named_twin(model, rng):
    """QPMethod(tasks=[...], limits=[...]) of the package's terms is the qp_wln step."""
    hand = HandPoseTask(position_cost=1e3, orientation_cost=np.degrees(1.0), hard=True)
    ours = QPMethod([JointWeightTask(weights="link"), hand], [JointPositionLimit()], "daqp")
    twin = get_method("qp_wln")
    assert ours.hard_limits and not ours.uses_criterion
    for q in random_q(model, rng, 6):
        error6 = rng.normal(size=6) * np.r_[[3e-3] * 3, [1e-2] * 3]
        np.testing.assert_array_equal(
            ours.step(model, q, error6, StepState()).dq, twin.step(model, q, error6, StepState()).dq
        )
    with pytest.raises(RhubmError, match="Task objects"):
        QPMethod([object()])
    with pytest.raises(RhubmError, match="Limit objects"):
        QPMethod([hand], [hand])


def test_track_takes_a_recipe_reference(model):
    q = 0.5 * (model.lower + model.upper)
    hand = model.hand_pose(q + np.linspace(0.0, 0.05, 10)[:, None] * np.ones(10))
    named = rhubm_qp.track(model, hand, q, method="qp_cwm", solver="osqp", A=2.0)
    text = rhubm_qp.track(model, hand, q, method="qp_cwm:solver=osqp;A=2")
    module = rhubm_qp.track(model, hand, q, method="rhubm_qp.ik.recipes:qp_cwm:A=2", solver="osqp")
    np.testing.assert_array_equal(named.q, text.q)
    np.testing.assert_array_equal(named.q, module.q)
    assert set(named.status) <= {Status.OK, Status.DAMPED}
    with pytest.raises(MethodError, match="given twice"):
        rhubm_qp.track(model, hand, q, method="qp_cwm:A=2", A=3.0)
