"""The one registry class: names are identifiers, a name is taken once, lookups name the known entries."""

import pytest

from formation_mj.registry import Registry


def test_registry_adds_looks_up_and_refuses_a_second_entry():
    reg: Registry[object] = Registry("widget")
    a, b = object(), object()
    assert reg.add("a", a) is a
    assert reg.add("a", a) is a  # the same entry again: a no-op
    with pytest.raises(ValueError, match="widget 'a' is already registered"):
        reg.add("a", b)
    with pytest.raises(ValueError, match="identifier"):
        reg.add("not a name", b)
    with pytest.raises(KeyError, match="unknown widget 'c'; known: a"):
        reg["c"]
    assert "a" in reg and reg.names() == ["a"] and len(reg) == 1 and reg.get("c") is None


def test_registry_sameness_can_be_equality():
    reg: Registry[tuple] = Registry("preset", same=lambda x, y: x == y)
    reg.add("p", (1, 2))
    assert reg.add("p", (1, 2)) == (1, 2)
