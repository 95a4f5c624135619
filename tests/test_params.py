import pytest

from bench.core.params import Param, ParamError, resolve_params


@pytest.mark.parametrize(
    ("param", "value", "expected"),
    [
        (Param(1), 3, 3),
        (Param(1), 4.0, 4),
        (Param(1.0), 2, 2.0),
        (Param(True), False, False),
        (Param("a", choices=("a", "b")), "b", "b"),
        (Param([1], type=list), (2, 3), [2, 3]),
    ],
)
def test_coerce_accepts_and_converts(param, value, expected):
    out = param.coerce(value)
    assert out == expected and type(out) is type(expected)


@pytest.mark.parametrize(
    ("param", "value", "needle"),
    [
        (Param(1), 2.5, "expected int"),
        (Param(1), True, "expected int"),
        (Param(1.0), "x", "expected float"),
        (Param(True), 1, "expected bool"),
        (Param("a", choices=("a", "b")), "c", "not one of"),
        (Param(1, low=0), -1, "below the minimum"),
        (Param(1.0, high=2.0), 3.0, "above the maximum"),
    ],
)
def test_coerce_refuses_with_reason(param, value, needle):
    with pytest.raises(ParamError, match=needle):
        param.coerce(value)


def test_resolve_names_unknown_parameter_and_suggests():
    declared = {"steps": Param(3), "noise": Param(0.1)}
    assert resolve_params(declared, {"steps": 5}, "task 'x'") == {"steps": 5, "noise": 0.1}
    with pytest.raises(ParamError) as err:
        resolve_params(declared, {"step": 5}, "task 'x'")
    assert str(err.value).startswith("step: unknown parameter of task 'x'")
    assert "did you mean 'steps'" in str(err.value)


def test_infinite_values_are_refused_unless_the_parameter_declares_them():
    from bench.core.params import Param, ParamError

    with pytest.raises(ParamError, match="finite number, got inf"):
        Param(0.1, "noise std", low=0.0).coerce(float("inf"))
    with pytest.raises(ParamError, match="finite"):
        Param(0.1, "a gain").coerce(float("-inf"))
    assert Param(10.0, "a limit", allow_inf=True).coerce(float("inf")) == float("inf")
