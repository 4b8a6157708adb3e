"""Seed 000 in MuJoCo: scenarios/seed000_sine*.toml with each follower law (issue 4).

The shipped files run the omni_planner leader on the sine p_w(t) = (0.3 t, 0.5 sin(2 pi 0.3 t / 4))
with two omni followers in a 1 m wedge at +-135 deg (docs/models.md §2.5). Acceptance:
- without obstacles, each follower's final look-ahead-point error is at most 3 cm;
- with the two posts: no centre within r_c of a post, no chassis-chassis contact, and the error
  back below 5 cm within 5 s after the last robot leaves the last detection band;
- the collision-radius check at load (exit status 2 naming robots[i].controller);
- the RBF weights stay bounded over 60 s, and sigma grows past an injected force.
The obstacle acceptance runs drop the file's 0.1 s leader-state delay: a delay lags every law's
slot by |s(t) - s(t - 0.1 s)|, up to 62 mm on this sine, which the delay test checks on its own.

`python tools/seed000_comparison.py` prints the C000-1/2 comparison of docs/seed000.md §6.
"""

from __future__ import annotations

import math
import os
from dataclasses import replace
from functools import cache
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "disable")

import numpy as np
import pytest

from formation_mj.cli import main
from formation_mj.control.controllers import get_controller
from formation_mj.control.obstacles import collision_radius, detection_radius
from formation_mj.runner import RunResult, obstacles_for_laws, run
from formation_mj.scenario.options import Communication, Disturbance
from formation_mj.scenario.schema import Scenario, load_scenario

ROOT = Path(__file__).resolve().parents[2]
SINE = ROOT / "scenarios" / "seed000_sine.toml"
OBSTACLES = ROOT / "scenarios" / "seed000_sine_obstacles.toml"
FOLLOWERS = ("rbf_dsmc_omni", "apf", "consensus")
# The obstacle runs end 6 s after the last band exit (about 17 s: docs/seed000.md §6).
OBSTACLE_RUN_S = 23.0
DELAY_S = load_scenario(OBSTACLES).options.communication.delay  # docs/models.md §2.5: 0.1 s


def scenario(path: Path, follower: str, *, delay: float = 0.0, **changes: object) -> Scenario:
    """A shipped file with `follower` for every follower and a leader-state delay of `delay` [s]
    (0: none, whatever the file says)."""
    sc = load_scenario(path, controllers={"follower": follower})
    comm = Communication(delay=delay) if delay > 0.0 else None
    return replace(sc, options=replace(sc.options, communication=comm), **changes)


@cache
def run_cached(path: Path, follower: str, duration: float, delay: float = 0.0,
               force: tuple[float, float] | None = None, force_from: float = 0.0) -> RunResult:
    """One run per distinct set-up (several tests read the same run); `force` [N] on f1 from `force_from`."""
    sc = scenario(path, follower, delay=delay)
    if force is not None:
        push = Disturbance("constant", ("f1",), force=force, t_start=force_from)
        sc = replace(sc, options=replace(sc.options, disturbances=(push,)))
    res = run(sc, duration=duration)
    assert res.ok, res.reason
    return res


def law_gains(sc: Scenario, i: int) -> dict:
    """Robot i's law gains as the law sees them: defaults, then the scenario's."""
    spec = sc.robots[i]
    return {**get_controller(spec.controller).defaults, **sc.gains_for(spec)}


def lookahead_points(res: RunResult) -> np.ndarray:
    """(n, R, 2) look-ahead points P = p + d e(theta)."""
    pose, d = res.trajectory["pose"], res.trajectory["lookahead"]
    return pose[:, :, :2] + d[None, :, None] * np.stack([np.cos(pose[:, :, 2]), np.sin(pose[:, :, 2])], axis=-1)


def in_band(res: RunResult) -> np.ndarray:
    """(n, R) bool: the leader's centre within r_b of a post, a follower's P within r_b + d (the bands
    the laws use: docs/seed000.md §2.5), with the scenario's radii (the leader's omni_planner gains)."""
    sc, traj = res.scenario, res.trajectory
    gains = law_gains(sc, 0)
    obstacles = obstacles_for_laws(sc)
    pose, big_p, d = traj["pose"][:, :, :2], lookahead_points(res), traj["lookahead"]
    band = np.zeros(pose.shape[:2], bool)
    for o in obstacles:
        r_b = detection_radius(o, res.params[0], gains)
        band[:, 0] |= np.linalg.norm(pose[:, 0] - o.center, axis=-1) < r_b
        band[:, 1:] |= np.linalg.norm(big_p[:, 1:] - o.center, axis=-1) < r_b + d[None, 1:]
    return band


# -- the collision-radius check at load ---------------------------------------------------------

def _variant(tmp_path: Path, follower: str, edits: list[tuple[str, str]]) -> Path:
    """The obstacle file with `follower` written in and text `edits` (old, new) applied."""
    text = OBSTACLES.read_text().replace('controller = "rbf_dsmc_omni"', f'controller = "{follower}"')
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new)
    path = tmp_path / f"{follower}.toml"
    path.write_text(text)
    return path


# post_b grows to 0.2 m: r_c = 0.4 m < 0.2 + 0.25 m. The leader's own r_c is raised where the
# follower's check is the one under test, so the first robot rejected is the follower.
BIG_POST = ("pos = [5.0, 0.5]\nradius = 0.1", "pos = [5.0, 0.5]\nradius = 0.2")
LEADER_OK = ('k_gamma = 2.0\nradii = "absolute"\nr_c = 0.4\n', 'k_gamma = 2.0\nradii = "absolute"\nr_c = 0.5\n')
# margins: r_c = 0.1 + 0.25 - 0.01 m puts the collision circle inside the footprints
NEGATIVE_MARGIN = ('k_gamma = 2.0\nv_max = 1.0\nradii = "absolute"\nr_c = 0.4\nr_b = 1.0\n',
                   'k_gamma = 2.0\nv_max = 1.0\nradii = "margin"\nr_c = -0.01\nr_b = 0.6\n')


@pytest.mark.parametrize(("follower", "edits", "key", "needle"), [
    ("rbf_dsmc_omni", [BIG_POST], "robots[0].controller: omni_planner", "0.450 m"),
    ("rbf_dsmc_omni", [BIG_POST, LEADER_OK], "robots[1].controller: rbf_dsmc_omni", "0.450 m"),
    ("consensus", [BIG_POST, LEADER_OK], "robots[1].controller: consensus", "0.450 m"),
    ("consensus", [NEGATIVE_MARGIN], "robots[1].controller: consensus", "r_c = 0.340 m (margin)"),
    ("apf", [("k_rep = 0.1", "k_rep = 0.0")], "robots[1].controller: apf", "k_rep = 0.0"),
], ids=["planner", "rbf", "consensus", "consensus-margin", "apf"])
def test_validate_rejects_collision_radius_below_footprints(tmp_path, capsys, follower, edits, key, needle):
    assert main(["validate", str(_variant(tmp_path, follower, edits))]) == 2
    err = capsys.readouterr().err
    assert key in err and needle in err and "obstacle 'post_" in err, err


@pytest.mark.parametrize("follower", FOLLOWERS)
def test_validate_accepts_shipped_radii(tmp_path, capsys, follower):
    # The shipped radii pass (r_c = 0.4 m >= 0.1 + 0.25 m) with every follower law.
    assert main(["validate", str(_variant(tmp_path, follower, []))]) == 0
    assert "ok" in capsys.readouterr().out


# -- MuJoCo runs --------------------------------------------------------------------------------

@pytest.mark.parametrize("follower", FOLLOWERS)
def test_final_formation_error_without_obstacles(follower):
    res = run_cached(SINE, follower, 10.0)
    err = res.trajectory["position_error"][:, 1:]
    # Started 8.5 cm and 18.7 cm off; every law makes the error decay at 1 s^-1 (K_e, k_att, k_c).
    assert err[0].min() > 0.08
    assert err[-1].max() <= 0.03


def test_delay_lags_the_slot_by_its_displacement_over_the_delay():
    # Followers that track the slot of the leader state they receive, DELAY_S old, sit at
    # s(t - DELAY_S); their error against the true slot is then |s(t) - s(t - DELAY_S)|.
    res = run_cached(SINE, "rbf_dsmc_omni", 10.0, delay=DELAY_S)
    traj = res.trajectory
    lag = round(DELAY_S / res.scenario.control_period)
    slot = traj["slot"][:, 1:]
    predicted = np.linalg.norm(slot[lag:] - slot[:-lag], axis=-1)
    err = traj["position_error"][lag:, 1:]
    late = traj["t"][lag:] > 5.0
    assert predicted[late].max() > 0.03
    assert np.abs(err[late] - predicted[late]).max() < 0.005


def _obstacle_checks(res: RunResult) -> None:
    sc, traj = res.scenario, res.trajectory
    t, pose = traj["t"], traj["pose"][:, :, :2]
    band = in_band(res)
    # The posts matter: the leader froze its reference, and both followers entered a band.
    assert np.nanmax(traj["diag/leader/frozen"]) == 1.0
    assert band[:, 1:].any(axis=0).all()
    for o in obstacles_for_laws(sc):
        r_c = collision_radius(o, res.params[0], law_gains(sc, 0))
        gap = np.linalg.norm(pose - o.center, axis=-1)
        assert gap.min() > r_c, f"{o.name}: a centre came within {gap.min():.3f} m < r_c = {r_c} m"
    assert int(np.count_nonzero(traj["robot_contacts"])) == 0
    assert int(np.count_nonzero(traj["obstacle_contacts"])) == 0
    exit_index = int(np.nonzero(band.any(axis=1))[0][-1]) + 1
    t_exit = float(t[exit_index])
    assert t_exit + 5.0 < t[-1], f"the run ends before t_exit + 5 s = {t_exit + 5.0:.2f} s"
    after = t >= t_exit + 5.0
    worst = float(traj["position_error"][after, 1:].max())
    assert worst < 0.05, f"error {worst:.3f} m at t >= {t_exit:.2f} + 5 s"


def test_obstacles_rbf_dsmc_omni():
    _obstacle_checks(run_cached(OBSTACLES, "rbf_dsmc_omni", OBSTACLE_RUN_S))


@pytest.mark.slow
@pytest.mark.parametrize("follower", ["apf", "consensus"])
def test_obstacles_baselines(follower):
    _obstacle_checks(run_cached(OBSTACLES, follower, OBSTACLE_RUN_S))


def test_switching_gain_grows_past_an_injected_force():
    # 30 N along +x on f1 from 5 s: an acceleration of 30/21.4 = 1.40 m/s^2 on the body, of which
    # the forward channel sees at least cos(0.67 rad) = 0.78 of it (the sine's steepest heading).
    # Sliding in that channel needs sigma1 above it; undisturbed, sigma1 stays far below.
    t_on, push = 5.0, 30.0
    res = run_cached(SINE, "rbf_dsmc_omni", 10.0, force=(push, 0.0), force_from=t_on)
    calm = run_cached(SINE, "rbf_dsmc_omni", 10.0)
    m_e = res.params[1].mass_effective
    steepest = math.atan(2.0 * math.pi * 0.5 / 4.0)  # the sine's largest heading, atan(2 pi A / lambda)
    need = push / m_e * math.cos(steepest)
    t = res.trajectory["t"]
    sigma, sigma_calm = res.trajectory["diag/f1/sigma1"], calm.trajectory["diag/f1/sigma1"]
    before = float(sigma[np.searchsorted(t, t_on) - 1])
    assert before < 0.5 * need
    assert float(sigma[-1]) > need
    assert float(sigma_calm[-1]) < 0.5 * need
    # and the error stays bounded: sliding is regained
    assert res.trajectory["position_error"][-1, 1] < 0.03


@pytest.mark.slow
def test_rbf_weights_stay_bounded_over_60_s():
    sc = scenario(SINE, "rbf_dsmc_omni", arena_half_size=(20.0, 4.0))
    res = run(sc, duration=60.0)
    assert res.ok, res.reason
    traj = res.trajectory
    t, dt = traj["t"], sc.control_period
    gains = law_gains(sc, 1)
    late = t > 30.0
    for name in ("f1", "f2"):
        norm = traj[f"diag/{name}/weight_norm"]
        sigma = np.stack([traj[f"diag/{name}/sigma1"], traj[f"diag/{name}/sigma2"]], axis=1)
        assert np.all(np.isfinite(norm))
        # Once sliding, a sampled sgn keeps |U| within one step's change, (sigma + |d|) T < 2 sigma T
        # while sigma exceeds the unmodelled load d, so each weight gains at most rate * 2 sigma_max T
        # per second (B <= 1).
        surface = np.stack([traj[f"diag/{name}/U1"], traj[f"diag/{name}/U2"]], axis=1)
        assert np.all(np.abs(surface[late]).max(axis=0) < 2.0 * sigma.max(axis=0) * dt)
        n_weights = 2 * len(gains["centres"])
        creep = float(norm[-1] - norm[late][0])
        bound = gains["rate"] * 2.0 * float(sigma.max()) * dt * 30.0 * math.sqrt(n_weights)
        assert 0.0 <= creep < bound, (name, creep, bound)
        assert float(norm.max()) < gains["weight_bound"] * math.sqrt(n_weights)
    assert traj["position_error"][late, 1:].max() < 1e-3
