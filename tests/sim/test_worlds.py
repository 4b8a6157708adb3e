"""W worlds in one loop (`runner.run_worlds`) give each world exactly the run it gets alone:
every trajectory array bit for bit and the metrics but their timing, for every robot type and
the nominal plant, with worlds that differ in seed, start jitter, sensor noise, perturbation
and gains; a world that diverges or whose law fails stops alone."""

from __future__ import annotations

import copy
import json
from typing import Any, ClassVar

import numpy as np
import pytest
import tomllib

from formation_mj.control.base import Command, Controller, Observation
from formation_mj.control.controllers import register_controller
from formation_mj.resources import scenario_dir
from formation_mj.runner import RunResult, run, run_worlds
from formation_mj.scenario.schema import parse_scenario

TIMING = ("wall_time_s", "real_time_factor")


def _shipped(name: str, duration: float) -> dict[str, Any]:
    data = tomllib.loads((scenario_dir() / f"{name}.toml").read_text())
    data["duration_s"] = duration
    data["metrics_from_s"] = duration / 2
    return data


def _varied(data: dict[str, Any], j: int, gains: tuple[str, str, float] | None = None) -> dict[str, Any]:
    """World j: its own seed, start jitter, sensor noise and mass/friction perturbation (and gain)."""
    d = copy.deepcopy(data)
    d["seed"] = 100 + j
    d["start_jitter"] = {"position_m": 0.01, "heading_deg": 2.0, "robots": "followers"}
    d["sensors"] = {"position_noise_m": 0.002 * (j % 2), "robots": "followers"}
    d["uncertainty"] = {"mass": 0.05 * j, "friction": 0.1, "robots": "all"}
    if gains is not None:
        law, key, value = gains
        d.setdefault("controllers", {}).setdefault(law, {})[key] = value * (1 + 0.1 * j)
    return d


def assert_same_run(batched: RunResult, alone: RunResult) -> None:
    assert (batched.status, batched.reason) == (alone.status, alone.reason)
    assert list(batched.trajectory) == list(alone.trajectory)
    for key, a in alone.trajectory.items():
        b = batched.trajectory[key]
        assert a.dtype == b.dtype and a.shape == b.shape, key
        if a.dtype.kind == "f":
            assert np.array_equal(a, b, equal_nan=True), key
        else:
            assert np.array_equal(a, b), key
    ma, mb = dict(alone.metrics), dict(batched.metrics)
    for key in TIMING:
        ma.pop(key), mb.pop(key)
    assert json.dumps(ma, sort_keys=True, default=str) == json.dumps(mb, sort_keys=True, default=str)  # NaN too


CASES = [  # (shipped scenario, plant, a gain that differs between the worlds)
    ("triangle_line", "mujoco", ("l_psi_fl", "alpha1", 2.0)),
    ("omni_wedge_line", "mujoco", ("l_psi_fl", "alpha2", 2.0)),
    ("seed000_sine", "mujoco", ("rbf_dsmc_omni", "k_e", 1.0)),
    ("seed003_type11_pair", "mujoco", None),
    ("seed002_task1_string_circle", "mujoco", ("ndob_smc", "eta", 3.0)),
    ("triangle_line", "nominal", ("l_psi_fl", "alpha1", 2.0)),
    ("seed003_type11_pair", "nominal", None),
]


@pytest.mark.parametrize(("name", "plant", "gains"), CASES)
def test_four_worlds_are_four_runs_alone(name, plant, gains):
    data = _shipped(name, 1.0)
    if plant == "nominal":
        data.pop("uncertainty", None)
    scenarios = [_varied(data, j, gains) for j in range(4)]
    if plant == "nominal":
        for s in scenarios:
            s.pop("uncertainty")
    parsed = [parse_scenario(s, name=name) for s in scenarios]
    batched = run_worlds(parsed, plant=plant)
    assert len({float(r.trajectory["pose"][-1, -1, 0]) for r in batched}) == 4  # the worlds did differ
    for sc, res in zip(parsed, batched, strict=True):
        assert_same_run(res, run(sc, plant=plant))


def test_worlds_on_threads_give_the_same_runs():
    data = _shipped("triangle_line", 0.5)
    parsed = [parse_scenario(_varied(data, j), name="t") for j in range(3)]
    one, two = run_worlds(parsed, threads=1), run_worlds(parsed, threads=2)
    for a, b in zip(one, two, strict=True):
        assert_same_run(b, a)


def test_a_world_that_diverges_stops_alone():
    """A huge push from 0.5 s throws one world's robot out of the arena mid-run: that world fails
    with the plant's reason, the others finish as they do alone."""
    data = _shipped("triangle_line", 1.5)
    scenarios = [_varied(data, j) for j in range(3)]
    scenarios[1]["disturbances"] = {"force": [{"kind": "constant", "robots": "leader", "force": [1e5, 0.0],
                                               "t_start": 0.5}]}
    parsed = [parse_scenario(s, name="t") for s in scenarios]
    batched = run_worlds(parsed)
    alone = [run(sc) for sc in parsed]
    assert alone[1].status == "failed" and 50 < len(alone[1].trajectory["t"]) < 151, alone[1].reason
    for b, a in zip(batched, alone, strict=True):
        assert_same_run(b, a)


@register_controller()
class _FailsAtStep(Controller):
    """Raises at the step given by its gain `at` (test law)."""

    name = "_test_fails_at_step"
    role = "follower"
    source = "test"
    description = "raises at a chosen step"
    defaults: ClassVar[dict[str, Any]] = {"at": 1e9}
    signals = ()

    def reset(self, obs: Observation) -> None:
        self.k = 0

    def step(self, obs: Observation) -> Command:
        self.k += 1
        if self.k > self.gains["at"]:
            raise RuntimeError("planned failure")
        return Command("velocity", np.array([0.1, 0.0]))


def test_a_world_whose_law_fails_stops_alone():
    """The law of one world raises at step 30: that world fails naming law, robot and step; the
    batch runs again without it and the others are their runs alone."""
    data = _shipped("triangle_line", 0.6)
    data["robots"][2]["controller"] = "_test_fails_at_step"
    scenarios = [_varied(data, j) for j in range(3)]
    scenarios[2]["controllers"] = {"_test_fails_at_step": {"at": 30}}
    parsed = [parse_scenario(s, name="t") for s in scenarios]
    batched = run_worlds(parsed)
    alone = [run(sc) for sc in parsed]
    assert alone[2].status == "failed" and "planned failure" in alone[2].reason and "step 30" in alone[2].reason
    for b, a in zip(batched, alone, strict=True):
        assert_same_run(b, a)


def test_worlds_with_different_references_share_a_batch():
    """Each world's leader follows its own reference (here: its own speed and start heading)."""
    data = _shipped("triangle_line", 0.5)
    scenarios = [_varied(data, j) for j in range(3)]
    scenarios[1]["reference"] = {**scenarios[1]["reference"], "speed": 0.05}
    parsed = [parse_scenario(s, name="t") for s in scenarios]
    batched = run_worlds(parsed)
    assert not np.array_equal(batched[0].trajectory["reference"], batched[1].trajectory["reference"])
    for sc, res in zip(parsed, batched, strict=True):
        assert_same_run(res, run(sc))


def test_worlds_with_their_own_disturbances_are_runs_alone():
    """The loads of a batch are computed once per disturbance list: worlds with two different
    lists, masses redrawn every step (so the mass-scaled sine loads change every step) and one
    world without loads each get the run they get alone."""
    data = _shipped("seed002_task1_string_circle", 0.3)
    scenarios = [copy.deepcopy(data) for _ in range(4)]
    for j, s in enumerate(scenarios):
        s["seed"] = j
    scenarios[1]["uncertainty"]["resample"] = "step"
    scenarios[2]["disturbances"] = {"force": [{"kind": "constant", "robots": "followers", "force": [3.0, -2.0],
                                               "torque": 0.2, "t_start": 0.1, "t_end": 0.2}]}
    del scenarios[3]["disturbances"]
    parsed = [parse_scenario(s, name="t") for s in scenarios]
    batched = run_worlds(parsed)
    alone = [run(sc) for sc in parsed]
    quiet = alone[3].trajectory["pose"][-1]
    assert all(np.abs(a.trajectory["pose"][-1] - quiet).max() > 1e-4 for a in alone[:3])  # the loads acted
    for b, a in zip(batched, alone, strict=True):
        assert_same_run(b, a)
