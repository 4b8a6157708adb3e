"""The audit's verdicts on synthetic trajectories: for every measure and every test kind, a case
where the claim is true (`holds`), one where it is false (`does not hold`), one inside the noise
(`inconclusive`); plus not applicable, identical seeds, and contact in the window."""

from dataclasses import replace

import numpy as np
import pytest

from formation_mj.audit import MEASURES, Claim, Run, check_seeds_vary, evaluate_one, report, seed_values
from formation_mj.audit.claims import Source, Window
from formation_mj.audit.verdicts import (
    BY_CONSTRUCTION,
    FAILS,
    HOLDS,
    INCONCLUSIVE,
    NOT_APPLICABLE,
    UNDECIDABLE,
    decide,
    sign_test_can_decide,
)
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
        "bearing_error": z2.copy(), "position_error": z2.copy(), "tracking_error": np.zeros(N),
        "robot_reference": np.where(np.arange(2)[None, :, None] == 0, 0.0, np.nan) * np.ones((N, 2, 3)),
        "motor_saturated": np.zeros((N, 2), bool), "input_saturated": np.zeros((N, 2), bool), "robot_contacts": np.zeros(N, int),
        "obstacle_contacts": np.zeros(N, int),
        **{f"diag/f1/{s}": np.zeros(N) for s in ("s1", "s2", "e1", "e2", "dhat1", "dhat2")},
    }
    metrics = {"plant": plant, "robots": {"leader": {"role": "leader"}, "f1": {"role": "follower"}}, "formation": {}}
    return Run(True, "", traj, metrics)


def run_with(measure: str, x: float, plant: str = "mujoco") -> Run:
    """A run in which `measure` of f1 is (about) x."""
    run = base_run(plant)
    tr = run.trajectory
    if measure == "metric":
        run.metrics["robots"]["f1"]["position_error_final_m"] = x
        tr["position_error"][:, 1] = x  # what metrics.json was computed from
    elif measure == "sliding_mode_ratio":  # s(0) = 1, f = 0.5: s reaches 0 at 2x = x |s(0)|/f, then e decays at 12 x
        for s, e in (("s1", "e1"), ("s2", "e2")):
            tr[f"diag/f1/{s}"] = np.where(2.0 * x > T, 1.0 - T / (2.0 * x), 1e-4 * np.cos(T / 0.003))  # chatter
            tr[f"diag/f1/{e}"] = np.where(2.0 * x > T, 0.05, 0.05 * np.exp(-12.0 * x * (T - 2.0 * x)))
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
    "sliding_mode_ratio": ("within", 0.1, {"signals": ["s1", "s2"], "errors": ["e1", "e2"], "gain": 0.5, "rate": 12.0},
                           1.0, 1.5),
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
    kw.setdefault("window", Window("project", "test"))
    return Claim("X", "", "s.toml", measure, ("followers",), args, test, threshold, Source("project", "test"), **kw)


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
    threshold, window, end = v.flips
    assert end.startswith("window end")
    flip_t = float(threshold.split()[1])
    assert 0.0200 < flip_t < 0.0202  # the interval's upper end
    flip_w = float(window.split()[2])
    assert 2.5 < flip_w < 3.5  # the window must not reach back into the transient
    assert decide("below", flip_t * 0.999, [[0.02 * (1 + 0.01 * z) for z in Z]]).verdict == INCONCLUSIVE


class NoRunner:
    """A runner that must not be asked: the claim is decided without running."""

    def __call__(self, c, laws, plant, k):
        raise AssertionError("the claim should not have been run")


def test_a_quick_window_that_does_not_fit_the_run_is_undecidable_and_not_run():
    """C003-1 measured the last 20 s of a 60 s run from a 3 s quick run: NaN, read as 'does not hold'."""
    c = claim("rms_position_error_after", "below", 0.05, {"start": 40.0}, quick_seeds=3, quick_duration=3.0)
    v = evaluate_one(c, "mujoco", NoRunner(), quick=True)
    assert v.verdict == UNDECIDABLE and "starts at 40 s" in v.detail
    # a window that starts in the run but whose sentence needs the whole run (C001-1: reaching at 23 s)
    c = claim("rms_position_error_after", "below", 0.05, {"start": 0.0}, quick_seeds=3, quick_duration=5.0,
              window=Window("paper", "reached at 23 s", end_s=26.0))
    v = evaluate_one(c, "mujoco", NoRunner(), quick=True)
    assert v.verdict == UNDECIDABLE and "ends at 26 s" in v.detail
    # the same claim on a run long enough is decided
    runs = [run_with("rms_position_error_after", 0.02 * (1 + 0.01 * z)) for z in Z[:3]]
    assert evaluate_one(replace(c, quick_duration=30.0), "mujoco", FakeRunner({(): runs}), quick=True).verdict == HOLDS


def test_an_empty_window_is_never_a_failed_claim():
    c = claim("rms_position_error_after", "below", 0.05, {"start": 20.0}, seeds=3, quick_seeds=3)
    runs = [run_with("rms_position_error_after", 0.02) for _ in range(3)]  # the runs end at 10 s
    assert evaluate_one(c, "mujoco", FakeRunner({(): runs}), quick=True).verdict == UNDECIDABLE
    with pytest.raises(ScenarioError, match="after the run ends"):
        evaluate_one(c, "mujoco", FakeRunner({(): runs}), quick=False)


def test_a_sign_test_over_fewer_than_6_seeds_is_undecidable_in_quick():
    assert not sign_test_can_decide(5) and sign_test_can_decide(6)
    a, b = np.array([1.0, 1.1, 1.2]), np.array([2.0, 2.2, 2.4])  # lower in every seed
    d = decide("less_than", 1.0, [a, b], method="sign")
    assert d.verdict == INCONCLUSIVE and not d.reachable and "needs 6" in d.detail
    assert decide("less_than", 1.0, [np.r_[a, a], np.r_[b, b]], method="sign").verdict == HOLDS  # 6 seeds decide
    c = claim("metric", "less_than", 1.0, {"key": "position_error_final_m"}, controllers={"follower": "a"},
              against=({"follower": "b"},), method="sign", quick_seeds=3, quick_duration=10.0)
    runs_a = [run_with("metric", x) for x in a]
    runs_b = [run_with("metric", x) for x in b]
    for k, r in enumerate(runs_a + runs_b):
        r.trajectory["pose"][0, 1, 0] = 0.001 * k
    runner = FakeRunner({(("follower", "a"),): runs_a, (("follower", "b"),): runs_b})
    v = evaluate_one(c, "mujoco", runner, quick=True)
    assert v.verdict == UNDECIDABLE and "cannot decide" in v.detail
    assert evaluate_one(replace(c, seeds=3), "mujoco", runner, quick=False).verdict == INCONCLUSIVE


@pytest.mark.parametrize("method", ["t", "sign"])
def test_an_effect_inside_the_margin_is_inconclusive_never_holds(method):
    """C000-2 'held' on a 0.05 % difference, lower in every paired seed."""
    rng = np.random.default_rng(2)
    b = 0.0425 * (1 + 0.05 * rng.uniform(-1, 1, 10))
    tiny = b * (1 - 0.0005 * (1 + 0.1 * Z))  # 0.05 % lower in every seed
    assert decide("less_than", 1.0, [tiny, b], method=method).verdict == HOLDS  # without a margin
    assert decide("less_than", 1.0, [tiny, b], method=method, margin=0.1).verdict == INCONCLUSIVE
    assert decide("less_than", 1.0, [b, tiny], method=method, margin=0.1).verdict == INCONCLUSIVE  # not 'fails' either
    assert decide("less_than", 1.0, [0.5 * b, b], method=method, margin=0.1).verdict == HOLDS
    assert decide("less_than", 1.0, [2.0 * b, b], method=method, margin=0.1).verdict == FAILS
    # a difference: the margin is in the measure's units
    assert decide("less_than", 1.0, [b - 0.001, b], paired="difference", method=method, margin=0.01).verdict == INCONCLUSIVE
    assert decide("less_than", 1.0, [b - 0.02, b], paired="difference", method=method, margin=0.01).verdict == HOLDS


def test_by_construction_is_per_plant_and_is_a_verdict():
    c = claim("rms_position_error_after", "below", 0.05, {"start": 0.0}, seeds=10,
              by_construction={"nominal": "the nominal plant integrates the law exactly"})
    runs = [run_with("rms_position_error_after", 0.02 * (1 + 0.01 * z), plant="nominal") for z in Z]
    v = evaluate_one(c, "nominal", FakeRunner({(): runs}), quick=False)
    assert v.verdict == BY_CONSTRUCTION and "would be holds" in v.detail and "integrates" in v.detail
    assert evaluate_one(c, "mujoco", FakeRunner({(): runs}), quick=False).verdict == HOLDS
    text = report([v], quick=False)
    assert "**nominal: true by construction:**" in text and "| not applicable (by construction) |" in text


def test_the_sliding_mode_measure_needs_no_band_and_measures_the_decay():
    """C001-1: s chattering at 1.5e-3 after reaching on time (above the old 1e-3 band, which gave no
    finite value) is reached; an error that decays at half of k is measured as 0.5."""
    args = CASES["sliding_mode_ratio"][2]
    run = run_with("sliding_mode_ratio", 1.0)
    for s in ("s1", "s2"):
        x = run.trajectory[f"diag/f1/{s}"]
        run.trajectory[f"diag/f1/{s}"] = np.where(T < 2.0, x, 1.5e-3 * np.cos(T / 0.003))
    value = MEASURES["sliding_mode_ratio"].fn(run.trajectory, run.metrics, "f1", **args)
    assert abs(value - 1.0) < 0.02
    run.trajectory["diag/f1/e2"] = np.where(T < 2.0, 0.05, 0.05 * np.exp(-6.0 * (T - 2.0)))
    value = MEASURES["sliding_mode_ratio"].fn(run.trajectory, run.metrics, "f1", **args)
    assert abs(value - 0.5) < 0.02
    run.trajectory["diag/f1/s2"] = np.ones(N)  # never reached
    assert MEASURES["sliding_mode_ratio"].fn(run.trajectory, run.metrics, "f1", **args) == np.inf


def test_the_observer_error_is_measured_against_the_disturbance_the_observer_can_follow():
    """C002-4 in MuJoCo: second differences of l turn sampling noise into spikes of 20-50 in d, which
    no observer follows; averaged over the observer's time constant they are gone."""
    run = run_with("ndob_estimate_error_max", 0.0)
    rng = np.random.default_rng(3)
    run.trajectory["l"] = run.trajectory["l"] + 1e-4 * rng.standard_normal((N, 2))  # 0.1 mm sampling noise
    fn = MEASURES["ndob_estimate_error_max"].fn
    assert fn(run.trajectory, run.metrics, "f1", start=0.0, smooth_s=0.02) > 1.0
    assert fn(run.trajectory, run.metrics, "f1", start=0.0, smooth_s=0.46) < 0.3


def test_windows_of_metric_measures_enter_the_flip_analysis():
    """C001-2's verdict hangs on the run's end; a `metric` measure's window was never varied."""
    c = claim("metric", "below", 0.02, {"key": "position_error_final_m"}, seeds=10)
    runs = []
    for z in Z:
        r = run_with("metric", 0.01 * (1 + 0.01 * z))
        r.trajectory["position_error"][:, 1] = np.where(T < 6.0, 0.5, 0.01 * (1 + 0.01 * z))
        runs.append(r)
    v = evaluate_one(c, "mujoco", FakeRunner({(): runs}), quick=False)
    assert v.verdict == HOLDS
    end = next(f for f in v.flips if f.startswith("window end"))
    assert "does not hold" in end
    flip = float(end.split()[2])
    assert 5.5 < flip < 6.5


def test_why_is_printed_for_its_plant_only_and_values_carry_their_interval():
    c = claim("rms_position_error_after", "below", 0.05, {"start": 0.0}, seeds=10,
              why={"mujoco": "tyre creep slows the reaching"})
    runs = [run_with("rms_position_error_after", 0.1 * (1 + 0.01 * z)) for z in Z]
    verdicts = [evaluate_one(c, plant, FakeRunner({(): runs}), quick=False) for plant in ("nominal", "mujoco")]
    assert [v.verdict for v in verdicts] == [FAILS, FAILS]
    lines = report(verdicts, quick=False).splitlines()
    assert [("tyre creep" in line) for line in lines if line.startswith("  - nominal:")] == [False]
    assert [("tyre creep" in line) for line in lines if line.startswith("  - mujoco:")] == [True]
    lo, hi = verdicts[0].intervals[0]
    assert lo < 0.1 < hi and f"0.1 [{lo:.4g}, {hi:.4g}]" in "\n".join(lines)
