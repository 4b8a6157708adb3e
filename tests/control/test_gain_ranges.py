"""Every shipped law declares the range its proof needs for each gain; its defaults satisfy them;
a value outside fails, naming the law."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from formation_mj.control.controllers import all_controllers
from formation_mj.control.gains import GainError, check_gains

SHIPPED = {n: law for n, law in all_controllers().items() if law.__module__.startswith("formation_mj.control.laws.")}


def _errors(law, gains) -> list[GainError]:
    found: list[GainError] = []
    check_gains(law.name, law.gain_ranges, gains, law.defaults, found.append)
    return found


def test_sixteen_shipped_laws():
    assert len(SHIPPED) == 16  # the papers' 15 and `external` (the caller's commands)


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


RATES = {"l_psi_fl": ("alpha1", "alpha2"), "gao_smc": ("k1", "k2"), "omni_planner": ("k_p",), "kanayama": ("k_x",),
         "shojaei_nn_of": ("Lambda",)}


@pytest.mark.parametrize("name", sorted(RATES))
def test_a_rate_gain_fails_where_its_sampled_loop_is_unstable(name):
    """e' = -k e closed through a command held for T is e[n+1] = (1 - k T) e[n]: k T < 2. The
    gate passed alpha1 = 1e6 at 10 ms before (it checked the sign only)."""
    law = SHIPPED[name]
    declared = {k for k, r in law.gain_ranges.items() if r.per_period is not None}
    assert declared == set(RATES[name])
    for key in declared:
        found: list[GainError] = []
        check_gains(law.name, law.gain_ranges, {key: 1e6}, law.defaults, found.append, period=0.01)
        (err,) = found
        assert err.unstable and err.key == key
        assert f"{key} T = 1e+04" in err.message and f"expected {key} < 200" in err.message
        for ok in (199.0, 1e6):  # below the bound; and without a period (a law used outside a scenario)
            found.clear()
            check_gains(law.name, law.gain_ranges, {key: ok}, law.defaults, found.append,
                        period=0.01 if ok < 200 else None)
            assert found == []


def test_the_rate_bound_is_where_the_l_psi_loop_stops_converging():
    """l_psi_fl on the nominal plant, the distance error 9 cm at the start: at alpha1 T = 1.8 it
    decays (each step flips its sign, |1 - alpha1 T| = 0.8); at 2.2 it grows step by step (x 1.2)
    and never settles within 0.5 s. The gate refuses 2.2 (naming the key) and lets 1.8 through."""
    import numpy as np

    from formation_mj.runner import run
    from formation_mj.scenario.errors import ScenarioError
    from formation_mj.scenario.schema import parse_scenario, parse_toml

    text = (Path(__file__).resolve().parents[2] / "scenarios" / "triangle_line.toml").read_text()
    errors = {}
    for at in (1.8, 2.2):
        gains = text.replace("alpha1 = 2.0", f"alpha1 = {at / 0.01:g}")
        if at > 2:
            with pytest.raises(ScenarioError, match=r"controllers\.l_psi_fl\.alpha1: .*alpha1 T = 2\.2"):
                parse_scenario(parse_toml(gains, "s.toml"))
            gains = gains.replace("seed = 0", 'seed = 0\nallow_unstable_gains = "the sampled loop beyond k T = 2"')
        res = run(parse_scenario(parse_toml(gains, "s.toml")), plant="nominal", duration=0.5)
        errors[at] = np.abs(res.trajectory["distance_error"][:, 1])
    calm, wild = errors[1.8], errors[2.2]
    assert calm[0] > 0.05 and calm[-1] < 1e-3 * calm[0]
    assert wild[0] < wild[1] < wild[2] < wild[3]
    assert np.min(wild[10:]) > 0.05 * wild[0]
