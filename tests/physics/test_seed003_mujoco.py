"""Seed 003 (Shojaei 2017, reconstruction) on MuJoCo physics: the shipped scenarios end to end.

`shojaei_nn_of` reads only noisy poses (σ = 2 mm, `[sensors] position_noise_m`), and commands wheel
torques (type (2,0)) or rear-axle torque and steering rate (type (1,1)). Claims (docs/models.md
§5.6): C003-1, the formation is reached without velocity measurements (final error in a small ball;
the task's bound is 5 cm); C003-2, no sustained actuator saturation (no motor saturated for more than
10 % of the run). The default suite runs shortened durations chosen from the measured transients
(docs/seed003.md §9, worst robot: example 1 within 2.3 mm by 5 s, example 2 within 1.5 cm by 8 s,
the 3 m comparison within 3.4 cm by 12 s and 3 mm by 15 s), each a few seconds past the time its
worst robot enters 5 cm; the full-length runs are `slow`.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from formation_mj.runner import run
from formation_mj.scenario.options import Options
from formation_mj.scenario.schema import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
FINAL_MAX_M = 0.05
MOTOR_SATURATION_MAX = 0.10
SHORT = {"seed003_type11_pair": 8.0, "seed003_type20_five": 12.0, "seed003_comparison": 16.0}


def followers(res) -> dict[str, dict]:
    return {n: m for n, m in res.metrics["robots"].items() if m["role"] == "follower"}


def assert_formation(res, bound: float = FINAL_MAX_M) -> None:
    assert res.ok, res.reason
    for name, m in followers(res).items():
        assert m["position_error_final_m"] <= bound, f"{name}: {m['position_error_final_m']:.4f} m"
        assert m["motor_saturation_fraction"] <= MOTOR_SATURATION_MAX, name
    assert np.max(res.trajectory["robot_contacts"]) == 0  # nobody crashed into anybody on the way


@pytest.mark.parametrize("name", sorted(SHORT))
def test_shojaei_reaches_the_formation_in_physics(name: str) -> None:
    res = run(SCENARIOS / f"{name}.toml", duration=SHORT[name])
    assert_formation(res)
    # the robots did start far off: the bound is not met trivially
    assert all(np.nanmax(res.trajectory["position_error"][:2, i]) > 0.4
               for i, r in enumerate(res.trajectory["roles"]) if r == "follower")


def test_type11_law_converges_on_its_nominal_model() -> None:
    """The (1,1) law on the bicycle model it was designed on (drive_steer with the steering extension)."""
    res = run(SCENARIOS / "seed003_type11_pair.toml", plant="nominal", duration=8.0)
    assert_formation(res, bound=0.01)


@pytest.mark.parametrize("law", ["shojaei_nn_of", "hgo_nn_backstepping"])
def test_recorded_position_error_is_the_laws_own_tracking_error(law: str) -> None:
    """The laws drive P = p + d e(θ) onto p_L + l_d e(θ_L + ψ_d): noise-free, the loop's |P - slot| equals
    the law's |e| at every step (docs/seed003.md §2)."""
    sc = load_scenario(SCENARIOS / "seed003_type20_five.toml", controllers={"follower": law})
    res = run(replace(sc, options=Options(), metrics_from=0.0), plant="nominal", duration=2.0)  # no noise, no load
    tr = res.trajectory
    for i, n in enumerate(tr["robot_names"]):
        e = np.hypot(tr[f"diag/{n}/e1"], tr[f"diag/{n}/e2"])
        np.testing.assert_allclose(e, tr["position_error"][:, i], rtol=1e-9, atol=1e-12)
        assert e[0] > 0.9  # started 1 m off


def test_comparison_controller_is_selectable() -> None:
    sc = load_scenario(SCENARIOS / "seed003_comparison.toml", controllers={"follower": "hgo_nn_backstepping"})
    assert {r.controller for r in sc.robots} == {"hgo_nn_backstepping"}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(SHORT))
def test_full_length_runs(name: str) -> None:
    """C003-1 over the whole run: final error and RMS over the metrics window (last 20 s in example 2)."""
    res = run(SCENARIOS / f"{name}.toml")
    assert_formation(res, bound=0.02)
    for m in followers(res).values():
        assert m["position_error_rms_m"] < 0.02


@pytest.mark.slow
def test_comparison_hgo_saturates_longer_than_shojaei() -> None:
    """C003-5 on the comparison case: the Tee & Ge HGO controller spends more of the run with its torque
    requests at the motor's current limit than the saturated design (docs/seed003.md §9)."""
    path = SCENARIOS / "seed003_comparison.toml"
    ours = run(path)
    hgo = run(load_scenario(path, controllers={"follower": "hgo_nn_backstepping"}))

    def at_limit(res) -> float:
        tr = res.trajectory
        lim = tr["torque_limit"][:, None, None]
        req = np.abs(np.transpose(tr["torque_request"], (1, 0, 2)))
        return float(np.nanmean(np.any(req >= lim - 1e-9, axis=2)))

    assert_formation(ours)
    assert at_limit(hgo) > 2.0 * at_limit(ours)
