"""ParamSpec without ROS: what a start-up value becomes, the one-line errors and their words
(the nodes' start-up check, ros/parameters.py, calls these; test_parameters_startup.py runs
them through real nodes)."""

from __future__ import annotations

import pytest

from ssmr_control.control.config import ConfigError, ParamSpec, law_defaults
from ssmr_control.core.params import ControlParams

F = ParamSpec("k1", 1.2, "gain", 0.0, 100.0)
I = ParamSpec("fault_seed", 0, "seed", 0, 2147483647)
B = ParamSpec("autostart", True, "start")
S = ParamSpec("law", "robust", "law", choices=("paper", "robust"))
FREE = ParamSpec("mission_file", "", "path")
LIST3 = ParamSpec("initial_pose", [0.0, 0.0, 0.0], "pose")
LIST_ANY = ParamSpec("chi_curve_chi", [], "curve")


def test_what_each_kind_allows_in_words():
    assert F.allowed() == "a floating-point number in [0, 100] (an integer is taken as one)"
    assert I.allowed() == "an integer in [0, 2147483647]"
    assert B.allowed() == "true or false"
    assert S.allowed() == "one of paper, robust"
    assert FREE.allowed() == "a string"
    assert LIST3.allowed() == "a list of 3 numbers"
    assert LIST_ANY.allowed() == "a list of numbers"
    assert ParamSpec("x", 0.5, "no range").allowed() == \
        "a floating-point number (an integer is taken as one)"
    assert ParamSpec("x", 0.5, "r", 0.001, 2.5).allowed() == \
        "a floating-point number in [0.001, 2.5] (an integer is taken as one)"
    assert ParamSpec("x", (1,), "t").allowed() == "a value of type tuple"
    # bounds read as people write them: no 2.14748e+09, but 1e+16 beyond what int() shows well
    assert ParamSpec("x", 1, "r", -5, 1e16).allowed() == "an integer in [-5, 1e+16]"


def test_a_value_is_taken_as_the_parameter_s_type():
    assert F.check(2) == 2.0 and isinstance(F.check(2), float)
    assert F.check(0) == 0.0 and F.check(100.0) == 100.0        # the range is inclusive
    assert I.check(7) == 7 and isinstance(I.check(7), int)
    assert B.check(False) is False
    assert S.check("paper") == "paper"
    assert LIST3.check([1, 2, 3.5]) == [1.0, 2.0, 3.5]
    assert LIST_ANY.check([]) == [] and LIST_ANY.check((1.5, 2)) == [1.5, 2.0]


@pytest.mark.parametrize("spec, value, kind", [
    (F, "fast", "a string"), (F, True, "a boolean"), (F, [1.0], "a list of 1"),
    (I, 1.5, "a floating-point number"), (I, False, "a boolean"),
    (B, 1, "an integer"), (B, "true", "a string"),
    (S, 3, "an integer"), (FREE, None, "NoneType"),
    (LIST3, [1.0, 2.0], "a list of 2"), (LIST3, [1.0, True, 2.0], "a list of 3"),
    (LIST3, 1.0, "a floating-point number"), (LIST_ANY, ["a"], "a list of 1"),
])
def test_a_wrong_type_is_one_line_naming_the_value_its_kind_and_what_is_allowed(spec, value, kind):
    with pytest.raises(ConfigError) as err:
        spec.check(value)
    assert str(err.value) == (f"{spec.name} := {value!r} has the wrong type ({kind}); "
                              f"allowed: {spec.allowed()}")


@pytest.mark.parametrize("spec, value", [(F, -0.5), (F, 100.5), (F, 1000), (I, -1),
                                         (I, 2147483648)])
def test_out_of_range_is_one_line_with_the_range(spec, value):
    with pytest.raises(ConfigError) as err:
        spec.check(value)
    assert str(err.value) == f"{spec.name} := {value!r} is out of range; allowed: {spec.allowed()}"


def test_the_paper_law_gets_the_paper_s_x_icr_and_its_reference_point():
    assert law_defaults("paper") == ({"x_icr": ControlParams().x_icr}, {"odom_point": "cog"})
    assert ControlParams().x_icr == 0.045
    for law in ("robust", "astolfi", "mppi"):
        assert law_defaults(law) == ({}, {})
