"""The registry class itself (each kind's contract tests live with their concern)."""
from __future__ import annotations

import pytest

from cdpm_plan.errors import InputError
from cdpm_plan.registry import Registry


class _Thing:
    def __init__(self, name: str) -> None:
        self.name = name


def _fresh() -> Registry:
    reg = Registry("widget", "widget", "cdpm_plan.errors")   # a provider that registers nothing
    return reg


def test_register_get_and_order() -> None:
    reg = _fresh()
    a, b = reg.register(_Thing("a")), reg.register(_Thing("b"))
    assert reg.get("a") is a and reg.get("b") is b
    assert reg.names() == ("a", "b") and list(reg) == ["a", "b"] and len(reg) == 2 and "a" in reg


def test_decorator_and_explicit_name() -> None:
    reg = _fresh()

    @reg.register(name="f")
    def f() -> int:
        return 1

    assert reg.get("f") is f


def test_unknown_name_is_input_error_with_key_and_choices() -> None:
    reg = _fresh()
    reg.register(_Thing("a"))
    with pytest.raises(InputError) as e:
        reg.get("zzz")
    assert e.value.where == {"key": "widget"} and "choose one of a" in str(e.value)
    with pytest.raises(InputError):
        reg.get(["unhashable"])  # type: ignore[arg-type]


def test_duplicates_and_empty_names_are_programming_errors() -> None:
    reg = _fresh()
    reg.register(_Thing("a"))
    with pytest.raises(ValueError):
        reg.register(_Thing("a"))
    with pytest.raises(ValueError):
        reg.register(_Thing(""))
