"""Every shipped law declares the range its proof needs for each gain; its defaults satisfy them;
a value outside fails, naming the law."""

from __future__ import annotations

import math

import pytest

from formation_mj.control.gains import GainError, check_gains
from formation_mj.control.registry import all_controllers

SHIPPED = {n: law for n, law in all_controllers().items() if law.__module__.startswith("formation_mj.control.laws.")}


def _errors(law, gains) -> list[GainError]:
    found: list[GainError] = []
    check_gains(law.name, law.gain_ranges, gains, law.defaults, found.append)
    return found


def test_fifteen_shipped_laws():
    assert len(SHIPPED) == 15


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_every_gain_declared_and_defaults_in_range(name):
    law = SHIPPED[name]
    assert set(law.gain_ranges) == set(law.defaults)
    assert all(r.why for r in law.gain_ranges.values())
    assert _errors(law, law.defaults) == []


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_out_of_range_and_wrong_kind_fail_naming_the_law(name):
    law = SHIPPED[name]
    for key, rng in law.gain_ranges.items():
        if rng.kind == "number" and rng.lo == 0.0:
            bad = -1.0 if not isinstance(law.defaults[key], list | tuple) else [-1.0] * len(law.defaults[key])
            (err,) = _errors(law, {key: bad})
            assert err.unstable and err.key == key and err.message.startswith(f"{name}: ")
        if rng.kind in ("number", "flag", "choice"):
            (err,) = _errors(law, {key: "a string"})
            assert not err.unstable
        if rng.kind == "number":
            (err,) = _errors(law, {key: math.nan})
            assert not err.unstable
