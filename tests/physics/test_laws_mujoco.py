"""Issue 3: the seed 001/002/004 laws on the MuJoCo robots (docs/physics-results.md).

Acceptance (slow): every seed 002 follower law holds task 1 under the paper's nominal conditions
(no uncertainty, no disturbances, the printed input limits) with a final position error within
max(3 cm, 2 x its nominal-plant error); the literal Defoort variant, and seed 001's law on task 1,
are recorded as they are. Fast representatives check what the laws' theorems predict on the
physical robots: the sliding-surface decay rate J/K, the l-psi decay rate alpha, seed 001's
reaching law with the measured tyre creep, and every seed 004 tracker on every path. The drive
tests check that accelerations arrive with their sign and size, and that a wheel that loses grip
comes back. `python tools/physics_tables.py` prints the tables of docs/physics-results.md (`... issue6`:
those of §4.6, task 1 as shipped with ndob_smc).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tomllib

from formation_mj.control.base import Command, Observation, ReferenceSample, RobotState
from formation_mj.control.controllers import get_controller
from formation_mj.control.laws.ndob_smc import SURFACES
from formation_mj.metrics import lumped_disturbance
from formation_mj.robots.drive import Drive, DriveGains
from formation_mj.runner import RunResult, prepare, run
from formation_mj.scenario.schema import Scenario, load_scenario, parse_scenario
from formation_mj.sim.mujoco_plant import MujocoPlant

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
TASK1 = SCENARIOS / "seed002_task1_string_circle.toml"
FLOOR = 0.03  # [m] the acceptance floor of issue 3
J_OVER_K = 2.0 / 3.0  # seed 002's surfaces: J = diag(2, 2), K = diag(3, 3), so on s = 0 e decays at J/K
# The shipped drive before issue 3 (integrated-acceleration tracking, no traction control).
OLD_DRIVE = {"acceleration": "track", "k_slip": 0.0}

# (law, gains): the seed 002 follower laws that must pass task 1 (issue 3)
TASK1_LAWS = [
    ("l_psi_fl", {}),
    ("sole_smc", {}),
    ("ndob_smc", {"surface": "paper"}),
    ("ndob_smc", {"surface": "corrected"}),
    ("defoort_2smc", {"variant": "fallback"}),
]
TRACKERS = ("kanayama", "samson_nti", "dynamic_fl", "dynamic_static_fl")
PATHS = ("line", "cubic", "semicircle")


# -- scenario helpers ----------------------------------------------------------------------------
def task1(law: str, gains: dict[str, Any] | None = None, *, robots: tuple[str, ...] = ("leader", "f2", "f3"),
          nominal_conditions: bool = True, drive: dict[str, Any] | None = None) -> Scenario:
    """Seed 002 task 1 with `law` on every follower; `nominal_conditions` drops [uncertainty] and
    [disturbances] (the paper's nominal case), keeping the printed input limits and start poses.
    `drive` replaces the followers' drive gains (not validated: the schema knows only k_v, k_omega, k_lateral)."""
    data = tomllib.loads(TASK1.read_text())
    if nominal_conditions:
        data.pop("uncertainty", None)
        data.pop("disturbances", None)
    data["robots"] = [r for r in data["robots"] if r["name"] in robots]
    for r in data["robots"]:
        if "follows" in r:
            r["controller"] = law
            r["gains"] = dict(gains or {})
    sc = parse_scenario(data, name="seed002_task1", source=str(TASK1))
    return with_drive(sc, drive) if drive else sc


def with_drive(sc: Scenario, drive: dict[str, Any]) -> Scenario:
    """The scenario with `drive` as every follower's DriveGains keywords."""
    return replace(sc, robots=tuple(replace(r, drive={**r.drive, **drive}) if r.follows else r for r in sc.robots))


def follower_summary(res: RunResult, t_from: float = 10.0) -> dict[str, dict[str, float]]:
    """Per follower: final and RMS (from t_from) position error [m], saturation fractions; and contacts."""
    tr = res.trajectory
    t, out = tr["t"], {}
    window = t >= min(t_from, 0.5 * t[-1])
    for i, name in enumerate(tr["robot_names"]):
        if tr["roles"][i] != "follower":
            continue
        pe = tr["position_error"][:, i]
        out[str(name)] = {
            "final": float(pe[-1]),
            "rms": float(np.sqrt(np.mean(pe[window] ** 2))),
            "input_sat": float(np.mean(tr["input_saturated"][:, i])),
            "motor_sat": float(np.mean(tr["motor_saturated"][:, i])),
        }
    out["contacts"] = {"fraction": float(np.mean(tr["robot_contacts"] > 0))}
    return out


def ndob_estimate_error_rms(res: RunResult, t_from: float = 10.0) -> dict[str, list[float]]:
    """Per NDOB follower: RMS over t >= t_from of d_hat - d in the (l, psi) channels [m/s^2, rad/s^2], with d the
    lumped disturbance T'' - G u of the recorded run (seed 002 eq. 7, `metrics.lumped_disturbance`)."""
    tr, out = res.trajectory, {}
    for i, name in enumerate(tr["robot_names"]):
        if f"diag/{name}/dhat1" not in tr:
            continue
        d_hat = np.column_stack([tr[f"diag/{name}/dhat1"], tr[f"diag/{name}/dhat2"]])
        err = (d_hat - lumped_disturbance(tr, i))[tr["t"] >= t_from]
        err = err[np.all(np.isfinite(err), axis=1)]
        out[str(name)] = np.sqrt(np.mean(err**2, axis=0)).tolist()
    return out


def centre_distance(tr: dict[str, np.ndarray], a: str, b: str) -> np.ndarray:
    """Distance between the chassis centres of robots a and b over the run [m]."""
    names = [str(n) for n in tr["robot_names"]]
    i, j = names.index(a), names.index(b)
    return np.hypot(*(tr["pose"][:, i, :2] - tr["pose"][:, j, :2]).T)


def log_decay_rate(t: np.ndarray, err: np.ndarray, t0: float, t1: float) -> float:
    """Least-squares rate r of err ~ exp(-r t) over [t0, t1] [1/s]."""
    m = (t >= t0) & (t <= t1)
    return float(-np.polyfit(t[m], np.log(err[m]), 1)[0])


def reversal_mask(t: np.ndarray, period: float = 20.0, half_width: float = 0.5) -> np.ndarray:
    """True outside the stop windows: +-half_width around each reversal t = P/4 + k P/2 of x_d = a sin(2 pi t / P)."""
    keep = np.ones_like(t, bool)
    for r in np.arange(period / 4, t[-1] + half_width, period / 2):
        keep &= np.abs(t - r) > half_width
    return keep


def tracker_error(law: str, path: str, plant: str, duration: float) -> dict[str, float]:
    """RMS and max tracking error outside the stop windows, from t = 2 s (after the start transient)."""
    sc = load_scenario(SCENARIOS / f"seed004_track_{path}.toml", controllers={"leader": law})
    res = run(sc, plant=plant, duration=duration)
    assert res.ok, res.reason
    t, e = res.trajectory["t"], res.trajectory["tracking_error"]
    m = reversal_mask(t) & (t >= 2.0)
    return {"rms": float(np.sqrt(np.mean(e[m] ** 2))), "max": float(e[m].max()),
            "max_all": float(e[t >= 2.0].max()), "motor_sat": float(np.mean(res.trajectory["motor_saturated"][:, 0]))}


# -- the drive layer -----------------------------------------------------------------------------
def _single(preset: str, period: float) -> tuple[MujocoPlant, Any]:
    sc = parse_scenario({
        "timestep_s": 0.001, "control_period_s": period, "arena": {"half_size_m": [20.0, 20.0]},
        "reference": {"type": "line", "start": [0, 0], "heading": 0, "speed": 0.1},
        "robots": [{"name": "r", "type": "diffdrive", "preset": preset, "pose": [0, 0, 0], "controller": "kanayama"}],
    })
    prep = prepare(sc)
    return MujocoPlant(prep.model, prep.params), prep.params[0]


@pytest.mark.parametrize("preset", ["seed002", "seed001"])
def test_acceleration_commands_arrive_with_their_sign_and_size(preset):
    """Command (a, beta) = (v_dot, w_dot) of the body: the measured rates match it (docs/models.md §7.1 (ii))."""
    plant, p = _single(preset, 0.001)
    drive = Drive(p, control_period=0.001)
    cmd = Command("acceleration", np.array([0.8, -6.0]))
    s0 = plant.states()[0]
    for _ in range(200):  # 0.2 s: far below the motor and grip limits of both robots
        s = plant.states()[0]
        plant.apply_voltages(0, drive.voltages(drive.torques(cmd, s), s.wheel_rates))
        plant.advance(0.001)
    s1 = plant.states()[0]
    assert not drive.slipping
    # The nominal model lacks the soft contact's rolling losses: measured 3.6 % (a) and 5.6 % (beta)
    # short on the 0.5 kg seed002 robot, 1 % on seed001's. A wrong sign, frame or mass (m for m_e:
    # +43 % on seed002) is far outside 7 %.
    assert (s1.u - s0.u) / 0.2 == pytest.approx(0.8, rel=0.07)
    assert (s1.omega - s0.omega) / 0.2 == pytest.approx(-6.0, rel=0.07)


def test_traction_control_brings_a_spinning_robot_back():
    """A burst far beyond grip (a = 1.5, beta = 15 for 1 s: 1.5 m/s at 15 rad/s needs 22 m/s^2 of
    lateral grip, the tyres give ~4.4) leaves the robot spinning; then a stabilising law
    (a = -2 u, beta = -2 (w - 1)) must bring it to (0, 1). Without traction control the robot is
    trapped: the wheels slip forward, kinetic friction supplies the centripetal force of the CoM
    (18 mm behind the axle) and the nominal -m d_c w^2 term keeps driving them."""
    final = {}
    for k_slip in (DriveGains().k_slip, 0.0):
        plant, p = _single("seed002", 0.001)
        drive = Drive(p, DriveGains(k_slip=k_slip), control_period=0.001)
        worst = 0.0
        for k in range(5000):
            s = plant.states()[0]
            a = np.array([1.5, 15.0]) if k < 1000 else np.array([-2.0 * s.u, -2.0 * (s.omega - 1.0)])
            tau = drive.torques(Command("acceleration", a), s)
            plant.apply_voltages(0, drive.voltages(tau, s.wheel_rates))
            plant.advance(0.001)
            slip = s.wheel_rates - p.rolling_rates(np.array([s.u, s.w, s.omega]))
            worst = max(worst, float(np.max(np.abs(slip))) * p.wheel_radius)
        final[k_slip] = (plant.states()[0], worst)
    s, worst = final[DriveGains().k_slip]
    assert abs(s.u) < 0.02 and abs(s.omega - 1.0) < 0.1
    assert worst < 0.5  # rim slip [m/s]; without traction control it reaches ~3.7 m/s
    trapped, worst_off = final[0.0]
    assert trapped.omega > 10.0 and worst_off > 2.0


# -- fast representatives of each law family -------------------------------------------------------
def test_seed002_surface_decay_rate_on_the_robot():
    """NDOB-SMC (corrected surface), follower 3 of task 1 in MuJoCo, the one that starts facing away
    and whose transient asks for more sideways grip than the tyres have (it wandered for 20 s with the
    old drive). Once on s = 0, e_dot = -(J/K) e, so the position error decays at J/K = 2/3 1/s
    (seed 002 eq. 16-21): fitted over 5-10 s, where the error (380 -> 20 mm) is far above the creep
    floor (~4 mm, slow tests); 25 % covers the fit's curvature from the reaching phase. And under the
    acceptance floor at 11 s."""
    res = run(task1("ndob_smc", {"surface": "corrected"}, robots=("leader", "f3")), plant="mujoco", duration=11.0)
    assert res.ok, res.reason
    t, pe = res.trajectory["t"], res.trajectory["position_error"][:, 1]
    assert log_decay_rate(t, pe, 5.0, 10.0) == pytest.approx(J_OVER_K, rel=0.25)
    assert pe[-1] < FLOOR


def test_lpsi_fl_decay_rate_on_the_robot():
    """l_psi_fl on task 1's follower 2 in MuJoCo: l_dot = alpha (l_d - l), psi_dot = alpha (psi_d - psi)
    (seed 004 C004-3: the decay rate is alpha within 20 %). Fitted over 3-4.5 s, after the
    saturated start (the law asks for 3 m/s and 30 rad/s at t = 0) and above the ~1 mm creep floor."""
    res = run(task1("l_psi_fl", robots=("leader", "f2")), plant="mujoco", duration=5.0)
    assert res.ok, res.reason
    t, pe = res.trajectory["t"], res.trajectory["position_error"][:, 1]
    assert log_decay_rate(t, pe, 3.0, 4.5) == pytest.approx(2.0, rel=0.2)


def _gao_reaching(res: RunResult, t0: float, t1: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Over [t0, t1]: the measured s-slopes; the reaching law's prediction on the robot; its creep part.

    s = e_dot_model + k e, with e_dot_model the law's unicycle model of e_dot (= s - k e from its
    diagnostics), so s_dot = A mu_dot_cmd + h + k delta + A (mu_dot - mu_dot_cmd) = -f sgn(s) + k delta
    + A (mu_dot - mu_dot_cmd): delta = e_dot (true, from the recorded e) - e_dot_model is what the
    tyres' sideways creep adds, and the last term the accelerations the robot fell short of the command.
    """
    tr = res.trajectory
    t = tr["t"]
    m = (t >= t0) & (t <= t1)
    s = np.stack([tr["diag/f1/s1"], tr["diag/f1/s2"]], axis=1)
    e = np.stack([tr["diag/f1/e1"], tr["diag/f1/e2"]], axis=1)
    k, f, d = 12.0, 0.5, res.params[1].lookahead
    creep = k * np.mean(np.gradient(e, t, axis=0)[m] - (s[m] - k * e[m]), axis=0)
    beta = tr["pose"][:, 1, 2] - tr["pose"][:, 0, 2]
    c, sn = np.cos(beta), np.sin(beta)
    a_matrix = np.stack([np.stack([-c, d * sn], -1), np.stack([-sn, -d * c], -1)], 1)  # (n, 2, 2), det = d
    shortfall = np.gradient(tr["vel"][:, 1, [0, 2]], t, axis=0) - tr["command"][:, 1, :2]
    actuator = np.einsum("nij,nj->ni", a_matrix, shortfall)[m].mean(axis=0)
    slope = np.polyfit(t[m], s[m], 1)[0]
    return slope, -f * np.sign(s[m].mean(axis=0)) + creep + actuator, creep


def test_seed001_reaching_law_with_tyre_creep():
    """gao_smc on seed 001 in MuJoCo. The law makes s_dot = -f sgn(s) exactly for a unicycle (k = 12,
    f = 0.5); on the robot the tyres creep sideways (w ~ -3 cm/s at 3 m/s and 1 rad/s), which the
    law's e_dot misses by delta, and the rolling losses leave the accelerations a few 0.01 short
    (_gao_reaching). Those two account for the measured slopes over 3-8 s to 0.02 1/s, and the creep
    changes them by more than 0.1 (-0.66 and -0.39 instead of -0.5). The start (the law asks for
    25 m/s^2 and 231 rad/s^2; the motors give 3.8 m/s^2 or 39 rad/s^2) leaves s larger than it began,
    so reaching takes longer than |s(0)| / f (docs/physics-results.md)."""
    res = run(SCENARIOS / "seed001_two_robot_smc.toml", plant="mujoco", duration=8.0)
    assert res.ok, res.reason
    slope, predicted, creep = _gao_reaching(res, 3.0, 8.0)
    np.testing.assert_allclose(slope, predicted, atol=0.02)
    assert np.all(np.abs(creep) > 0.1)
    tr = res.trajectory
    k2 = round(2.0 / 0.001)
    assert tr["diag/f1/s1"][k2] > tr["diag/f1/s1"][0] and tr["diag/f1/s2"][k2] > tr["diag/f1/s2"][0]


@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("law", TRACKERS)
def test_tracker_follows_seed004_path_on_the_robot(law, path):
    """Each tracker within 3 cm RMS of the reference outside the stop windows (+-0.5 s around each
    reversal, where |v_d| <= a (2 pi / P)^2 0.5 = 25 mm/s on the line), over one period (reversals at
    5 s and 15 s). Kanayama failed this (161 mm RMS on the nominal plant) before its heading term
    took |v_r| (see test_kanayama_lyapunov_decreases_when_reversing)."""
    err = tracker_error(law, path, "mujoco", 20.0)
    assert err["rms"] < FLOOR
    assert err["max"] < 2 * FLOOR


def test_kanayama_lyapunov_decreases_when_reversing():
    """Kanayama's V = (e1^2 + e2^2)/2 + (1 - cos e3)/K_y has V_dot = -K_x e1^2 - |v_r| K_th sin^2 e3 / K_y
    under the law for either sign of v_r (module docstring); the paper's v_r K_th would make it positive."""
    sc = load_scenario(SCENARIOS / "seed004_track_line.toml")
    law = get_controller("kanayama")(prepare(sc).params[0], {}, control_period=sc.control_period)
    g = law.gains
    rng = np.random.default_rng(3)
    for _ in range(200):
        v_r, w_r = rng.uniform(-0.3, 0.3), rng.uniform(-1, 1)
        x, y, th = *rng.uniform(-0.1, 0.1, 2), rng.uniform(-1.0, 1.0)
        ref = ReferenceSample(np.zeros(2), np.zeros(2), np.zeros(2), 0.0, v_r, w_r)
        v, w = law.step(Observation(t=0.0, own=RobotState(x, y, th), goal=ref)).values
        c, s = np.cos(th), np.sin(th)
        e1, e2, e3 = c * -x + s * -y, -s * -x + c * -y, -th
        e1d, e2d, e3d = w * e2 - v + v_r * np.cos(e3), -w * e1 + v_r * np.sin(e3), w_r - w
        v_dot = e1 * e1d + e2 * e2d + np.sin(e3) * e3d / g["k_y"]
        expected = -g["k_x"] * e1**2 - abs(v_r) * g["k_theta"] * np.sin(e3) ** 2 / g["k_y"]
        assert v_dot == pytest.approx(expected, abs=1e-12)
        assert v_dot <= 1e-12


# -- acceptance (slow) ----------------------------------------------------------------------------
def task1_pair(law: str, gains: dict[str, Any], duration: float = 20.0) -> tuple[dict, dict, RunResult, RunResult]:
    nominal = run(task1(law, gains), plant="nominal", duration=duration)
    mujoco = run(task1(law, gains), plant="mujoco", duration=duration)
    assert nominal.ok and mujoco.ok, (nominal.reason, mujoco.reason)
    return follower_summary(nominal), follower_summary(mujoco), nominal, mujoco


@pytest.mark.slow
@pytest.mark.parametrize(("law", "gains"), TASK1_LAWS, ids=lambda x: x if isinstance(x, str) else "-".join(map(str, x.values())))
def test_task1_holds_on_the_robot(law, gains):
    """Issue 3: final position error <= max(3 cm, 2 x nominal-plant error), both followers, 20 s."""
    nom, mj, _, _ = task1_pair(law, gains)
    for f in ("f2", "f3"):
        assert mj[f]["final"] <= max(FLOOR, 2.0 * nom[f]["final"]), (f, nom[f], mj[f])


@pytest.mark.slow
def test_task1_literal_defoort_misses_and_why():
    """The literal twisting on sigma = e (relative degree 2) asks for |beta| ~ 10^4 rad/s^2 and sits on
    the paper's |beta| <= 15 almost all the time, on both plants (docs/seed002.md §5): recorded, not passed."""
    nom, mj, _, _ = task1_pair("defoort_2smc", {"variant": "literal"})
    for s in (nom, mj):
        assert max(s["f2"]["final"], s["f3"]["final"]) > FLOOR
        assert min(s["f2"]["input_sat"], s["f3"]["input_sat"]) > 0.9


@pytest.mark.slow
def test_task1_gao_smc_follower3_is_blocked_by_the_leader():
    """gao_smc (seed 001's law, its printed gains) on task 1, 30 s. Follower 2 passes. Follower 3 does not:
    its sliding-mode path slides sideways through the leader's body (the nominal plant lets it, the
    look-ahead error decaying along x_L = -0.05 m), and in MuJoCo it is pinned against the leader's
    right flank, chassis in contact, s2 frozen. Recorded as a finding (docs/physics-results.md)."""
    nom, mj, nominal, mujoco = task1_pair("gao_smc", {}, duration=30.0)
    assert mj["f2"]["final"] <= max(FLOOR, 2.0 * nom["f2"]["final"])
    assert nom["f3"]["final"] < 1e-3 and mj["f3"]["final"] > 0.2
    r = nominal.params[0].body_radius + nominal.params[2].body_radius
    gap_nominal = np.hypot(*(nominal.trajectory["pose"][:, 2, :2] - nominal.trajectory["pose"][:, 0, :2]).T)
    assert gap_nominal.min() < 0.5 * r  # the nominal path runs through the leader's chassis
    tr, t = mujoco.trajectory, mujoco.trajectory["t"]
    late = t >= 20.0
    gap = np.hypot(*(tr["pose"][late, 2, :2] - tr["pose"][late, 0, :2]).T)
    assert np.all(np.abs(gap - r) < 3e-3)  # touching the leader
    assert np.mean(tr["robot_contacts"][late] > 0) > 0.9
    assert np.ptp(tr["diag/f3/s2"][late]) < 0.05  # no progress on the surface


@pytest.mark.slow
def test_task1_as_shipped_ndob_smc_f2_crosses_f3s_slot():
    """Issue 6: task 1 as shipped (+-15 % mass and inertia, eq. 27 disturbances) with ndob_smc, recorded as a finding
    (docs/physics-results.md §4.6). Corrected surface: RMS 10-20 s <= 2 cm, but f2's chassis touches f3's during
    the approach. Under the printed input limits f2 is flung out to e_l ~ 1 m and comes back along psi ~ psi_d, the
    ray on which f3's slot lies (string formation), after f3 has arrived. The law's own model makes the same crossing
    (nominal plant, same limits: the chassis would overlap), and it sees only the leader (the paper assumes
    collisions away, ideal condition 1): no gain of the law removes it (the candidates of §4.6). Paper surface: f2
    is pinned against the leader's chassis after 10 s, d_hat absorbing the contact force. d_hat - d is printed for
    both surfaces (the issue asks for it reported) and bounded, so that an observer wind-up would show."""
    runs = {s: run(task1("ndob_smc", {"surface": s}, nominal_conditions=False), plant="mujoco") for s in SURFACES}
    r = 2 * runs["corrected"].params[1].body_radius  # centre distance of two touching chassis [m]
    for surface, res in runs.items():
        assert res.ok, res.reason
        print(surface, "d_hat - d RMS 10-20 s (l, psi):", ndob_estimate_error_rms(res))
        for f, (bl, bpsi) in ndob_estimate_error_rms(res).items():
            assert bl < 0.2 and bpsi < 2.0, (surface, f, bl, bpsi)
    tr = runs["corrected"].trajectory
    t, touching = tr["t"], tr["robot_contacts"] > 0
    s = follower_summary(runs["corrected"])
    assert s["f2"]["rms"] <= 0.02 and s["f3"]["rms"] <= 0.02, s
    assert touching.any() and t[touching].max() < 10.0  # on the approach only
    assert np.all(centre_distance(tr, "f2", "f3")[touching] < r + 2e-3)  # the pair is f2-f3 ...
    for f in ("f2", "f3"):
        assert centre_distance(tr, "leader", f).min() > r + 0.03  # ... never the leader
    assert tr["distance_error"][:, 1].max() > 0.5  # f2 flung out, back from outside
    nominal = run(task1("ndob_smc", {"surface": "corrected"}, nominal_conditions=False), plant="nominal").trajectory
    assert centre_distance(nominal, "f2", "f3").min() < r  # the law's own path runs through f3's chassis
    tr, late = runs["paper"].trajectory, runs["paper"].trajectory["t"] >= 10.0
    assert np.mean(tr["robot_contacts"][late] > 0) > 0.9
    assert np.all(np.abs(centre_distance(tr, "leader", "f2")[late] - r) < 2e-3)  # f2 against the leader
    assert np.min(np.abs(tr["diag/f2/dhat2"][late])) > 10.0  # d_hat carries the contact force
    assert follower_summary(runs["paper"])["f2"]["rms"] > 0.02


@pytest.mark.slow
def test_seed001_converges_once_given_the_time():
    """Seed 001 in MuJoCo: 0.6 m off at the shipped 30 s because s reaches 0 late (start saturation and
    creep, test_seed001_reaching_law_with_tyre_creep); with 60 s the follower settles, C001-2's
    |e| < 1 cm (the residual is the creep bias, delta / k)."""
    short = run(SCENARIOS / "seed001_two_robot_smc.toml", plant="mujoco")
    long = run(SCENARIOS / "seed001_two_robot_smc.toml", plant="mujoco", duration=60.0)
    assert short.ok and long.ok
    assert short.trajectory["position_error"][-1, 1] > 0.3
    assert long.trajectory["position_error"][-1, 1] < 0.01
