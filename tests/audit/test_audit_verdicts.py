"""The audit's verdicts on synthetic trajectories: for every measure and every test kind, a case
where the claim is true (`holds`), one where it is false (`does not hold`), one inside the noise
(`inconclusive`); plus not applicable, identical seeds, and contact in the window."""

from dataclasses import replace

import numpy as np
import pytest

from formation_mj.audit import MEASURES, Claim, Run, check_seeds_vary, evaluate_one, seed_values
from formation_mj.audit.claims import Source
from formation_mj.audit.verdicts import FAILS, HOLDS, INCONCLUSIVE, NOT_APPLICABLE, decide
from formation_mj.scenario.errors import ScenarioError

T = np.arange(0.0, 10.0 + 1e-9, 0.01)
N = len(T)
NAMES = ["leader", "f1"]
Z = np.array([-1.0, 1.0, -0.5, 0.5, 0.0, -0.8, 0.8, -0.2, 0.2, 0.1])  # ten seeds' spread, mean 0.01


def base_run(plant: str = "mujoco") -> Run:
    """A leader and one follower at rest with every array a measure reads, all errors zero."""
    z2, z3 = np.zeros((N, 2)), np.zeros((N, 2, 3))
    traj = {
        "t": T, "robot_names": np.array(NAMES), "leaders": np.array(["", "leader"]), "lookahead": np.array([0.05, 0.05]),
        "pose": z3.copy(), "vel": z3.copy(), "command": z3.copy(), "reference": np.zeros((N, 3)),
        "l": np.full((N, 2), 0.1), "psi": np.full((N, 2), 1.0), "distance_error": z2.copy(),
        "bearing_error": z2.copy(), "position_error": z2.copy(), "robot_contacts": np.zeros(N, int),
        "obstacle_contacts": np.zeros(N, int),
        **{f"diag/f1/{s}": np.zeros(N) for s in ("s1", "s2", "dhat1", "dhat2")},
    }
    metrics = {"plant": plant, "robots": {"leader": {"role": "leader"}, "f1": {"role": "follower"}}, "formation": {}}
    return Run(True, "", traj, metrics)


def run_with(measure: str, x: float, plant: str = "mujoco") -> Run:
    """A run in which `measure` of f1 is (about) x."""
    run = base_run(plant)
    tr = run.trajectory
    if measure == "metric":
        run.metrics["robots"]["f1"]["position_error_final_m"] = x
    elif measure == "reaching_time_ratio":  # s(0) = 1, f = 0.5: reached at x |s(0)|/f
        for s in ("s1", "s2"):
            tr[f"diag/f1/{s}"] = np.maximum(1.0 - T / (2.0 * x), 0.0)
    elif measure == "first_time_below":
        for s in ("s1", "s2"):
            tr[f"diag/f1/{s}"] = 0.01 * np.exp(-(T - x))
    elif measure == "command_tv_per_s":
        tr["command"][:, 1, 0] = x * T  # a ramp: total variation x per second
    elif measure == "acceleration_tv_per_s":
        tr["vel"][:, 1, 0] = 0.5 * x * T**2  # acceleration x t: its total variation is x per second
    elif measure == "yaw_rate_tv_per_s":
        tr["vel"][:, 1, 2] = x * T
    elif measure == "decay_rate_over_gain":
        tr["distance_error"][:, 1] = 0.1 * np.exp(-2.0 * x * T)
    elif measure == "formation_error_moving":
        tr["reference"][:, 0] = 0.1 * T
        tr["distance_error"][:, 1] = 0.03 * x
    elif measure == "rms_position_error_after":
        tr["position_error"][:, 1] = x
    elif measure == "ndob_estimate_error_max":
        tr["diag/f1/dhat1"] = np.full(N, x)  # l, psi constant and no command: d = 0
    else:
        raise AssertionError(f"no synthetic run for measure {measure!r}: add one")
    return run


# measure -> (test, threshold, args, value where it holds, value where it does not)
CASES = {
    "metric": ("below", 0.02, {"key": "position_error_final_m"}, 0.01, 0.04),
    "reaching_time_ratio": ("within", 0.1, {"signals": ["s1", "s2"], "gain": 0.5}, 1.0, 1.5),
    "first_time_below": ("below", 3.5, {"signals": ["s1", "s2"], "bound": 0.01}, 2.0, 5.0),
    "command_tv_per_s": ("below", 1.0, {"channels": [0]}, 0.5, 2.0),
    "acceleration_tv_per_s": ("below", 1.0, {}, 0.5, 2.0),
    "yaw_rate_tv_per_s": ("below", 1.0, {}, 0.5, 2.0),
    "decay_rate_over_gain": ("within", 0.2, {"gain": 2.0}, 1.0, 0.5),
    "formation_error_moving": ("below", 1.0, {"l_tol": 0.03, "psi_tol": 0.1, "start": 1.0}, 0.5, 2.0),
    "rms_position_error_after": ("below", 0.05, {"start": 5.0}, 0.02, 0.1),
    "ndob_estimate_error_max": ("below", 0.3, {"start": 0.0}, 0.1, 0.6),
}


def claim(measure: str, test: str, threshold: float, args: dict, **kw) -> Claim:
    return Claim("X", "", "s.toml", measure, ("followers",), args, test, threshold, Source("project", "test"),
                 Source("project", "test"), **kw)


class FakeRunner:
    """Stands in for the audit's Runner: seed k of law set `laws` -> a prepared run."""

    def __init__(self, runs: dict):
        self.runs = runs

    def __call__(self, c, laws, plant, k):
        return self.runs[tuple(sorted(laws.items()))][k]


def test_every_measure_has_a_synthetic_case():
    assert set(CASES) == set(MEASURES)


@pytest.mark.parametrize("measure", sorted(CASES))
@pytest.mark.parametrize(("case", "verdict"), [("true", HOLDS), ("false", FAILS), ("noise", INCONCLUSIVE)])
def test_each_measure_gives_the_three_verdicts(measure, case, verdict):
    test, threshold, args, good, bad = CASES[measure]
    if case == "true":
        xs = good * (1 + 0.01 * Z)
    elif case == "false":
        xs = bad * (1 + 0.01 * Z)
    else:  # the seeds scatter across the threshold (for within: across its edge)
        edge = 1.0 + threshold if test == "within" else threshold
        xs = edge * (1 + 0.3 * Z)
    c = claim(measure, test, threshold, args)
    values, worst = seed_values(c, [run_with(measure, x) for x in xs], args)
    assert worst == ["f1"] * len(xs)
    assert decide(test, threshold, [values]).verdict == verdict, values


@pytest.mark.parametrize(("test", "threshold", "true", "false", "noise"), [
    ("below", 1.0, 0.5, 1.5, 1.0),
    ("above", 1.0, 1.5, 0.5, 1.0),
    ("within", 0.1, 1.0, 1.3, 1.1),
])
def test_threshold_tests(test, threshold, true, false, noise):
    assert decide(test, threshold, [true * (1 + 0.01 * Z)]).verdict == HOLDS
    assert decide(test, threshold, [false * (1 + 0.01 * Z)]).verdict == FAILS
    assert decide(test, threshold, [noise * (1 + 0.2 * Z)]).verdict == INCONCLUSIVE
    assert decide(test, threshold, [[true, true]]).verdict == INCONCLUSIVE  # no interval below 3 seeds
    assert decide(test, threshold, [[true, np.nan, true]]).verdict == FAILS  # a failed seed


@pytest.mark.parametrize(("paired", "method"), [("ratio", "t"), ("difference", "t"), ("ratio", "sign"),
                                                ("difference", "sign")])
def test_comparison_tests(paired, method):
    rng = np.random.default_rng(1)
    seed_effect = 1.0 + rng.uniform(0, 1, 10)  # seeds differ a lot, laws by a steady factor
    other = 2.0 * seed_effect
    kw = {"paired": paired, "method": method}
    assert decide("less_than", 1.0, [seed_effect, other], **kw).verdict == HOLDS
    assert decide("less_than", 1.0, [other, seed_effect], **kw).verdict == FAILS
    noisy = seed_effect * (1 + 0.05 * np.sign(Z) * (np.arange(10) % 3 + 1))  # as often above as below
    assert decide("less_than", 1.0, [noisy, seed_effect], **kw).verdict == INCONCLUSIVE
    assert decide("less_than", 0.3, [seed_effect, other], **kw).verdict == FAILS  # not 'dramatically' less
    # against two laws: holds only when it holds against both
    assert decide("less_than", 1.0, [seed_effect, other, noisy], **kw).verdict == INCONCLUSIVE
    assert decide("less_than", 1.0, [seed_effect, other, 0.5 * seed_effect], **kw).verdict == FAILS


def test_a_comparison_counts_a_never_finite_rival_as_beaten_and_a_failed_claimed_law_as_failing():
    a = np.linspace(1, 2, 10)
    b = np.full(10, np.inf)  # e.g. the other law never settles
    d = decide("less_than", 1.0, [a, b])
    assert d.verdict == HOLDS and "sign test" in d.detail
    assert decide("less_than", 1.0, [np.r_[a[:9], np.nan], 2 * a]).verdict == FAILS


def test_a_plant_that_cannot_produce_the_measure_is_not_applicable():
    c = claim("metric", "below", 0.1, {"key": "motor_saturation_fraction"}, seeds=3)
    runs = []
    for _ in range(3):
        r = base_run("nominal")
        r.metrics["robots"]["f1"]["motor_saturation_fraction"] = 0.0
        runs.append(r)
    v = evaluate_one(c, "nominal", FakeRunner({(): runs}), quick=False)
    assert v.verdict == NOT_APPLICABLE and "no motors" in v.detail
    for r in runs:
        r.metrics["plant"] = "mujoco"
    assert evaluate_one(c, "mujoco", FakeRunner({(): runs}), quick=False).verdict != NOT_APPLICABLE


def test_seeds_with_identical_trajectories_in_a_comparison_are_an_error():
    c = claim("metric", "less_than", 1.0, {"key": "position_error_final_m"}, controllers={"follower": "a"},
              against=({"follower": "b"},))
    same = [run_with("metric", 0.01) for _ in range(3)]
    varied = [run_with("metric", 0.02) for _ in range(3)]
    for k, r in enumerate(varied):
        r.trajectory["pose"][0, 1, 0] = 0.001 * k
    with pytest.raises(ScenarioError, match="identical trajectories"):
        check_seeds_vary(c, [varied, same])
    check_seeds_vary(c, [varied, varied])
    runner = FakeRunner({(("follower", "a"),): varied, (("follower", "b"),): same})
    with pytest.raises(ScenarioError, match="identical trajectories"):
        evaluate_one(replace(c, seeds=3), "mujoco", runner, quick=False)


def test_contact_in_the_window_prevents_holds_and_before_it_does_not():
    args = {"l_tol": 0.03, "psi_tol": 0.1, "start": 2.0}
    c = claim("formation_error_moving", "below", 1.0, args, seeds=10)
    runs = [run_with("formation_error_moving", 0.5 * (1 + 0.01 * z)) for z in Z]
    assert evaluate_one(c, "mujoco", FakeRunner({(): runs}), quick=False).verdict == HOLDS
    runs[3].trajectory["robot_contacts"][T > 1.0] = 0  # nothing yet
    runs[3].trajectory["robot_contacts"][(T > 1.0) & (T < 1.5)] = 1  # before the window: allowed
    v = evaluate_one(c, "mujoco", FakeRunner({(): runs}), quick=False)
    assert v.verdict == HOLDS and v.contacts.startswith("none")
    runs[3].trajectory["robot_contacts"][(T > 4.0) & (T < 4.5)] = 1
    v = evaluate_one(c, "mujoco", FakeRunner({(): runs}), quick=False)
    assert v.verdict == FAILS and "robots touched" in v.detail
    assert v.contacts.startswith("1/10 seeds") and "from 1.01 s" not in v.contacts


def test_the_worst_robot_decides():
    c = claim("rms_position_error_after", "below", 0.05, {"start": 0.0})
    runs = []
    for z in Z:
        r = run_with("rms_position_error_after", 0.01 * (1 + 0.01 * z))
        r.trajectory["robot_names"] = np.array(["leader", "f1", "f2"])
        r.metrics["robots"]["f2"] = {"role": "follower"}
        r.trajectory["position_error"] = np.column_stack([r.trajectory["position_error"], np.full(N, 0.2)])
        runs.append(r)
    v = evaluate_one(c, "mujoco", FakeRunner({(): runs}), quick=False)
    assert v.verdict == FAILS and v.worst == "f2"


def test_project_thresholds_and_windows_report_where_the_verdict_flips():
    args = {"start": 5.0}
    c = claim("rms_position_error_after", "below", 0.05, args, seeds=10)
    runs = []
    for z in Z:
        r = run_with("rms_position_error_after", 0.02 * (1 + 0.01 * z))
        r.trajectory["position_error"][T < 3.0, 1] = 1.0  # a large start transient
        runs.append(r)
    v = evaluate_one(c, "mujoco", FakeRunner({(): runs}), quick=False)
    assert v.verdict == HOLDS
    threshold, window = v.flips
    flip_t = float(threshold.split()[1])
    assert 0.0200 < flip_t < 0.0202  # the interval's upper end
    flip_w = float(window.split()[2])
    assert 2.5 < flip_w < 3.5  # the window must not reach back into the transient
    assert decide("below", flip_t * 0.999, [[0.02 * (1 + 0.01 * z) for z in Z]]).verdict == INCONCLUSIVE
