"""Seed 004's leader trackers on the nominal plant: convergence, signs, and DSFL's bumpless switching."""

from __future__ import annotations

from collections.abc import Callable
from functools import cache

import numpy as np
import pytest
from helpers import make_diffdrive, run_nominal

from formation_mj.control.base import Command, Observation, ReferenceSample, RobotState
from formation_mj.control.controllers import get_controller
from formation_mj.control.geometry import wrap
from formation_mj.control.laws.dynamic_static_fl import DYNAMIC, STATIC, static_fl
from formation_mj.control.laws.samson_nti import nti_gains

Reference = Callable[[float], ReferenceSample]
TRACKERS = ("samson_nti", "dynamic_fl", "dynamic_static_fl")


def circle_reference(radius: float, speed: float) -> Reference:
    """CCW circle through the origin, starting along +x: p = R (sin wt, 1 - cos wt), w = V / R."""
    w = speed / radius

    def ref(t: float) -> ReferenceSample:
        a = w * t
        p = radius * np.array([np.sin(a), 1.0 - np.cos(a)])
        dp = speed * np.array([np.cos(a), np.sin(a)])
        ddp = speed * w * np.array([-np.sin(a), np.cos(a)])
        return ReferenceSample(p, dp, ddp, a, speed, w)

    return ref


def seed004_reference(path: str, a: float = 0.5, period: float = 20.0) -> Reference:
    """Seed 004's back-and-forth paths: x_d = a sin(2 pi t / P) on y = 0 (line) or y = x^3 (cubic).

    theta_d = atan(y'), v_d = +-|p_dot_d| with the sign of x_dot_d, w_d = y'' x_dot_d / (1 + y'^2)
    (docs/models.md §1.3, §6.2): the robot stops and reverses at x = +-a.
    """
    om = 2.0 * np.pi / period

    def ref(t: float) -> ReferenceSample:
        x, dx, ddx = a * np.sin(om * t), a * om * np.cos(om * t), -a * om**2 * np.sin(om * t)
        y, y1, y2 = (x**3, 3.0 * x**2, 6.0 * x) if path == "cubic" else (0.0, 0.0, 0.0)
        dy, ddy = y1 * dx, y2 * dx**2 + y1 * ddx
        v = float(np.copysign(np.hypot(dx, dy), dx))
        return ReferenceSample(
            np.array([x, y]), np.array([dx, dy]), np.array([ddx, ddy]), float(np.arctan(y1)), v, y2 * dx / (1.0 + y1**2)
        )

    return ref


def track(name: str, ref: Reference, pose0: np.ndarray, duration: float, dt: float, **gains: float) -> dict:
    law = get_controller(name)(make_diffdrive(d=0.06), gains, control_period=dt)
    out = run_nominal([law], np.asarray(pose0, float)[None], lambda t, s: [ref(t)], duration)
    ref_p = np.array([ref(t).p for t in out["t"]])
    ref_th = np.array([ref(t).theta for t in out["t"]])
    out["err"] = np.linalg.norm(out["pose"][:, 0, :2] - ref_p, axis=1)
    out["heading_err"] = np.abs(wrap(out["pose"][:, 0, 2] - ref_th))
    # vel[k] (k >= 1) is the velocity command held over [t_{k-1}, t_k]: the law's command sequence.
    out["cmd"] = out["vel"][1:, 0][:, [0, 2]]
    out["sig"] = {k: np.array([d[0][k] for d in out["diag"]]) for k in out["diag"][0][0]}
    return out


# --- theorems on the nominal plant --------------------------------------------------------------

CIRCLE = circle_reference(0.4, 0.2)
START = np.array([-0.1, -0.05, -0.4])  # 11 cm and 0.4 rad off the reference at t = 0


@cache
def circle_run(name: str) -> dict:
    return track(name, CIRCLE, START, 5.0, 1e-3)


@pytest.mark.parametrize("name", TRACKERS)
def test_tracker_converges_on_circle(name: str) -> None:
    out = circle_run(name)
    t, err = out["t"], out["err"]
    assert err[0] >= 0.1 and out["heading_err"][0] >= 0.3
    # Every contender's linearised loop has its slowest pole near -1.4 ... -2 s^-1 with docs/models.md's gains,
    # so 1 mm is reached inside P / 4 = 5 s, the time seed 004's path takes to its first stop.
    assert err[t >= 4.5].max() < 1e-3
    assert out["heading_err"][-1] < 1e-3
    assert np.all(np.abs(out["cmd"]) < 5.0)


def test_nti_gains_place_the_linearised_poles() -> None:
    # Error dynamics linearised about e = 0 (docs/trackers.md): poles -2 zeta a and -zeta a +- j a sqrt(1 - zeta^2).
    zeta, b, v_d, w_d = 0.7, 100.0, 0.2, 0.5
    k1, k2, k3 = nti_gains(zeta, b, v_d, w_d)
    jac = np.array([[-k1, w_d, 0.0], [-w_d, 0.0, v_d], [0.0, -k2 * v_d, -k3]])
    a = np.hypot(w_d, np.sqrt(b) * v_d)
    expected = [
        -2 * zeta * a,
        complex(-zeta * a, a * np.sqrt(1 - zeta**2)),
        complex(-zeta * a, -a * np.sqrt(1 - zeta**2)),
    ]
    assert np.sort_complex(np.linalg.eigvals(jac)) == pytest.approx(np.sort_complex(np.array(expected)), abs=1e-9)


def test_dynamic_fl_error_follows_the_linear_closed_form() -> None:
    # DFL makes (x_ddot, y_ddot) = (u1, u2) exactly, so each Cartesian error obeys e'' + 4 e' + 4 e = 0:
    # e(t) = (e0 + (e0_dot + 2 e0) t) exp(-2 t), with e0_dot = p_dot_d(0) - xi(0) e(theta0) and xi(0) = v_d(0).
    out = circle_run("dynamic_fl")
    t, r0 = out["t"], CIRCLE(0.0)
    e0 = r0.p - START[:2]
    de0 = r0.dp - r0.v * np.array([np.cos(START[2]), np.sin(START[2])])
    closed = (e0[None] + (de0 + 2 * e0)[None] * t[:, None]) * np.exp(-2 * t)[:, None]
    measured = np.stack([out["sig"]["e_x"], out["sig"]["e_y"]], axis=1)
    assert np.abs(measured - closed).max() < 1e-3 * np.abs(e0).max()


def test_dsfl_is_dfl_while_the_reference_keeps_moving() -> None:
    # On the circle |v_d| = 0.2 m/s >> v_sw and |xi| stays >> xi_off: DSFL never leaves the dynamic mode.
    dsfl, dfl = circle_run("dynamic_static_fl"), circle_run("dynamic_fl")
    assert np.all(dsfl["sig"]["mode"] == DYNAMIC)
    assert np.array_equal(dsfl["cmd"], dfl["cmd"])


# --- signs: a displaced tracker's first command moves it back --------------------------------------

V_D = 0.2
LINE = ReferenceSample(np.zeros(2), np.array([V_D, 0.0]), np.zeros(2), 0.0, V_D, 0.0)
DISPLACED = {"left": (0.0, 0.05), "right": (0.0, -0.05), "ahead": (0.05, 0.0), "behind": (-0.05, 0.0)}


def first_command(name: str, x: float, y: float, theta: float = 0.0) -> tuple[Command, float]:
    """The first command for a robot at (x, y, theta) tracking LINE, and the law's xi_dot (DFL-type laws)."""
    law = get_controller(name)(make_diffdrive(d=0.06), control_period=1e-3)
    obs = Observation(0.0, RobotState(x, y, theta, u=V_D), LINE)
    law.reset(obs)
    xi0 = law.diagnostics().get("xi", 0.0)
    cmd = law.step(obs)
    return cmd, (law.diagnostics().get("xi", 0.0) - xi0) / law.control_period


@pytest.mark.parametrize("where", DISPLACED)
@pytest.mark.parametrize("name", TRACKERS)
def test_displaced_tracker_is_pushed_back(name: str, where: str) -> None:
    x, y = DISPLACED[where]
    cmd, xi_dot = first_command(name, x, y)
    v, w = cmd.values
    e1, e2 = -x, -y  # reference minus robot, robot frame = world frame at theta = 0
    if where in ("ahead", "behind"):
        # e1_dot = v_d - v: a velocity law must speed up when behind; DFL acts one level up, e1_ddot = -xi_dot.
        push = xi_dot if name != "samson_nti" else v - V_D
        assert np.sign(push) == np.sign(e1)
        assert w == pytest.approx(0.0, abs=1e-12)
    else:
        # e2_dot = 0 at this instant (no lateral velocity); e2_ddot = v_d (w_d - w): turn toward the reference.
        assert np.sign(w) == np.sign(e2)
        assert v == pytest.approx(V_D, abs=1e-12)


@pytest.mark.parametrize("x, theta", [(0.05, 0.0), (-0.05, 0.0), (0.0, 0.3), (0.0, -0.3)])
def test_static_law_regulates_x_and_theta(x: float, theta: float) -> None:
    v, w = static_fl(LINE, x, theta, 2.0, 2.0)
    # x_dot = v cos(theta) = x_dot_d - k_x (x - x_d) and theta_dot = w = -k_theta (theta - theta_d): both errors shrink.
    assert v * np.cos(theta) - V_D == pytest.approx(-2.0 * x)
    assert w == pytest.approx(-2.0 * theta)


# --- C004-1: DSFL vs DFL on seed 004's back-and-forth paths ------------------------------------------

DT_004 = 1e-2  # docs/models.md's control period for seed 004 (§0)
# The first stop, x_d = +a at P / 4 (the one at -a, 3P / 4, is its mirror image on both odd paths).
REVERSALS = (5.0,)
OFFSET = np.array([0.0, 0.01, np.deg2rad(10.0)])  # docs/models.md's start offset (§6.4): 1 cm lateral, 10 deg


@cache
def seed004_run(name: str, path: str, blend_time: float | None = None) -> dict:
    ref = seed004_reference(path)
    r0 = ref(0.0)
    gains = {} if blend_time is None else {"blend_time": blend_time}
    return track(name, ref, np.array([*r0.p, r0.theta]) + OFFSET, 6.2, DT_004, **gains)


def switch_windows(out: dict, blend_time: float) -> tuple[np.ndarray, np.ndarray]:
    """Masks over the command steps: within a switch (+ its blend) and away from every switch after t = 2 s."""
    mode = out["sig"]["mode"]
    t_sw = out["t"][np.nonzero(np.diff(mode))[0] + 1]
    t_step = out["t"][2:]  # the step cmd[k] -> cmd[k+1] ends at t_{k+2}
    near = np.zeros(len(t_step), bool)
    for ts in t_sw:
        near |= (t_step > ts - 2 * DT_004) & (t_step < ts + blend_time + 2 * DT_004)
    return near, ~near & (t_step > 2.0)


@pytest.mark.parametrize("path", ["line", "cubic"])
def test_dsfl_switches_near_stops_without_a_jump(path: str) -> None:
    blend = get_controller("dynamic_static_fl").defaults["blend_time"]
    out = seed004_run("dynamic_static_fl", path)
    mode, t = out["sig"]["mode"], out["t"]
    for t_rev in REVERSALS:
        assert mode[np.searchsorted(t, t_rev)] == STATIC
    assert np.count_nonzero(np.diff(mode)) == 2 * len(REVERSALS)
    steps = np.abs(np.diff(out["cmd"], axis=0))
    near, away = switch_windows(out, blend)
    # Allowance 10 %: |v_dot_d| itself peaks at the stops where the switches sit (~4 % above its value at
    # the window edges), so the reference alone makes v steps there slightly larger than anywhere else.
    assert np.all(steps[near].max(axis=0) <= 1.1 * steps[away].max(axis=0))
    assert out["err"][t > 3.0].max() < 1e-3


def test_dsfl_transfer_is_bumpless_and_fades_linearly() -> None:
    # A robot 2 cm left of a slowing reference: DFL asks w = k_p e_y / xi = -1.6 rad/s, the static law w = 0,
    # so a plain switch would step w by 1.6 rad/s. The transfer must start from the last command sent and
    # reach the static law after exactly blend_time; on the way back v must continue from the last v.
    law = get_controller("dynamic_static_fl")(make_diffdrive(d=0.06), control_period=0.01)
    g, own = law.gains, RobotState(0.0, 0.02, 0.0, u=0.05)
    speeds = [0.05] * 10 + [0.01] * 80 + [0.05] * 10  # v_d below v_sw for 0.8 s
    cmds, modes, laws = [], [], []
    for k, v_d in enumerate(speeds):
        obs = Observation(0.01 * k, own, ReferenceSample(np.zeros(2), np.array([v_d, 0.0]), np.zeros(2), 0.0, v_d, 0.0))
        if k == 0:
            law.reset(obs)
        xi_before = law.diagnostics()["xi"]
        cmds.append(law.step(obs).values)
        mode = law.diagnostics()["mode"]
        modes.append(mode)
        laws.append(np.array(static_fl(obs.goal, own.x, own.theta, g["k_x"], g["k_theta"])) if mode == STATIC else None)
        if mode == DYNAMIC:
            assert cmds[-1][0] == xi_before  # v = xi in the dynamic mode
    cmds, modes = np.array(cmds), np.array(modes)
    # Entry on the first slow sample; return once xi (= the commanded v, one sample old) exceeds xi_on.
    k_on, k_off = 10, 91
    assert np.all(modes[:k_on] == DYNAMIC) and np.all(modes[k_on:k_off] == STATIC) and np.all(modes[k_off:] == DYNAMIC)
    assert cmds[k_on - 1, 1] == pytest.approx(-1.6, rel=0.05)
    assert np.array_equal(cmds[k_on], cmds[k_on - 1])  # the switching step repeats the last command
    n_blend = round(g["blend_time"] / 0.01)
    offset = cmds[k_on - 1] - laws[k_on]
    for j in range(n_blend + 10):
        k = k_on + j
        assert cmds[k] == pytest.approx(laws[k] + max(0.0, 1 - j / n_blend) * offset, abs=1e-12)
    assert np.abs(np.diff(cmds[k_on - 1 : k_on + n_blend + 1, 1])).max() <= 1.6 / n_blend * 1.05
    assert cmds[k_off, 0] == cmds[k_off - 1, 0]  # xi re-initialised to the commanded v: no v step on return


@pytest.mark.parametrize("path", ["line", "cubic"])
def test_dfl_spikes_at_reversals_and_dsfl_does_not(path: str) -> None:
    dsfl, dfl = seed004_run("dynamic_static_fl", path), seed004_run("dynamic_fl", path)
    t = dsfl["t"][1:]
    window = np.any([np.abs(t - tr) < 1.0 for tr in REVERSALS], axis=0)
    peak = {k: np.abs(o["cmd"][window, 1]).max() for k, o in (("dsfl", dsfl), ("dfl", dfl))}
    ref = seed004_reference(path)
    w_d_max = max(abs(ref(tk).omega) for tk in t[window])
    # DSFL's w stays at the reference's own turning rate; DFL's w = u_perp / xi blows up as xi -> 0.
    assert peak["dsfl"] <= w_d_max + 0.05
    assert peak["dfl"] >= 5.0 * peak["dsfl"]
    late = t > 3.0
    rms_dw = {
        k: np.sqrt(np.mean((np.diff(o["cmd"][:, 1])[late[1:]] / DT_004) ** 2))
        for k, o in (("dsfl", dsfl), ("dfl", dfl))
    }
    assert rms_dw["dsfl"] < 0.1 * rms_dw["dfl"]
