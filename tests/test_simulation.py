"""The stepping `Simulation`: a caller's own law drives robots under physics; stepped without
commands it is `run` bit for bit; its samples are the trajectory the run records; resets and seeds;
robots that only the caller drives; and one clear error for each bad command."""

from __future__ import annotations

import numpy as np
import pytest

from formation_mj.control.base import Command
from formation_mj.resources import scenario_path
from formation_mj.runner import run, run_worlds
from formation_mj.scenario.schema import parse_scenario, parse_toml
from formation_mj.simulation import SAMPLE_KEYS, CommandError, Simulation

PLANTS = ("mujoco", "nominal")


def _data(name: str = "triangle_line") -> dict:
    path = scenario_path(name)
    return parse_toml(path.read_text(), str(path))


def slot_velocity_law(sample, lookahead: dict[str, float], gain: float = 2.0) -> dict[str, np.ndarray]:
    """A test's own follower law: the look-ahead point P = p + d e(theta) driven to its slot with
    the slot's own velocity as feed-forward, P' = S' + gain (S - P), as unicycle velocities
    (v, omega) through the inverse of P's Jacobian. S' follows from the leader's measured motion:
    S = p_L + l_d e(theta_L + psi_d) moves with v_L e(theta_L) + omega_L J (S - p_L)."""
    names, pose, vel, slot = sample.names[0], sample.pose[0], sample.vel[0], sample.slot[0]
    leader = names.index("leader")
    p_l, th_l = pose[leader, :2], pose[leader, 2]
    v_l, w_l = vel[leader, 0], vel[leader, 2]
    commands = {}
    for i, name in enumerate(names):
        if name == "leader":
            continue
        d, th = lookahead[name], pose[i, 2]
        p = pose[i, :2] + d * np.array([np.cos(th), np.sin(th)])
        rel = slot[i] - p_l
        s_dot = v_l * np.array([np.cos(th_l), np.sin(th_l)]) + w_l * np.array([-rel[1], rel[0]])
        p_dot = s_dot + gain * (slot[i] - p)
        c, s = np.cos(th), np.sin(th)
        commands[name] = np.array([c * p_dot[0] + s * p_dot[1], (-s * p_dot[0] + c * p_dot[1]) / d])
    return commands


@pytest.mark.parametrize("plant", PLANTS)
def test_a_callers_law_holds_the_formation(plant: str) -> None:
    """The followers of triangle_line driven by the test's law, the leader by its tracker: every
    follower's slot error stays below 2 cm over the last 5 s, and no robot touches another."""
    sim = Simulation("triangle_line", plant=plant)
    sample = sim.reset()
    lookahead = {p.name: p.lookahead for p in sim.prepared[0].params}
    errors = []
    while not sim.done:
        sample = sim.step(slot_velocity_law(sample, lookahead))
        errors.append((sample.t[0], sample.position_error[0, 1:].copy(), sample.robot_contacts[0]))
    [res] = sim.result()
    assert res.ok, res.reason
    last = np.array([e for t, e, _ in errors if t >= 15.0 - 1e-9])
    assert np.nanmax(last) < 0.02, np.nanmax(last)
    assert all(c == 0 for _, _, c in errors)
    assert not res.metrics["collision"]
    # in formation, a follower's look-ahead point sits at l_d e(psi_d) in its leader's frame
    frame = sample.leader_frame[0]
    for i in (1, 2):
        d, psi_d = lookahead[sample.names[0][i]], sample.psi_d[0, i]
        look = frame[i, :2] + d * np.array([np.cos(frame[i, 2]), np.sin(frame[i, 2])])
        assert np.allclose(look, 0.12 * np.array([np.cos(psi_d), np.sin(psi_d)]), atol=0.02)
    assert np.isnan(frame[0]).all()
    # the commands were the test's: the recorded command rows are the law's output, not l_psi_fl's
    assert np.isfinite(res.trajectory["command"][:, 1:, :2]).all()
    assert (res.trajectory["command_kind"][1:] == "velocity").all()


@pytest.mark.parametrize("plant", PLANTS)
def test_stepped_without_commands_is_run_bit_for_bit(plant: str) -> None:
    """W = 1 and W = 4: a Simulation stepped without commands gives the arrays `run` and
    `run_worlds` give (and they give the arrays of each world run alone)."""
    alone = run("seed002_task1_string_circle", plant=plant, duration=0.5)
    sim = Simulation("seed002_task1_string_circle", plant=plant, duration=0.5)
    sim.reset()
    while not sim.done:
        sim.step()
    [stepped] = sim.result()
    _same(stepped.trajectory, alone.trajectory)
    seeds = [0, 1, 2, 3]
    sim4 = Simulation("seed002_task1_string_circle", plant=plant, duration=0.5, seeds=seeds)
    sim4.reset()
    while not sim4.done:
        sim4.step({})
    batch = run_worlds([_with_seed("seed002_task1_string_circle", s) for s in seeds], plant=plant, duration=0.5)
    for a, b in zip(sim4.result(), batch, strict=True):
        _same(a.trajectory, b.trajectory)
    _same(batch[0].trajectory, alone.trajectory)


def _with_seed(name: str, seed: int):
    from dataclasses import replace

    from formation_mj.scenario.schema import load_scenario

    return replace(load_scenario(scenario_path(name)), seed=seed)


def _same(a: dict, b: dict) -> None:
    assert set(a) == set(b)
    for key in a:
        assert a[key].shape == b[key].shape, key
        assert np.array_equal(a[key], b[key], equal_nan=a[key].dtype.kind == "f"), key


@pytest.mark.parametrize("plant", PLANTS)
def test_samples_are_the_recorded_trajectory(plant: str) -> None:
    """Every sample `observe` gives equals the trajectory's sample of the same instant, key by key
    (formation errors by the metrics' own definitions, contacts and clearance as the run counts
    them): seed 003's comparison has a virtual leader, an obstacle and a formation change."""
    sim = Simulation("seed000_sine_obstacles", plant=plant, duration=1.5)
    samples = [sim.reset()]
    while not sim.done:
        samples.append(sim.step())
    [res] = sim.result()
    traj = res.trajectory
    assert len(samples) == len(traj["t"]) + 1  # the last step returns the state after the last sample
    for k, sample in enumerate(samples[:-1]):
        for key in SAMPLE_KEYS:
            want = traj[key][k]
            got = sample[key][0][: len(want)] if np.ndim(want) else sample[key][0]
            assert np.array_equal(got, want, equal_nan=True), (key, k, got, want)
        assert sample.status[0] == "ok"


def test_units_come_from_the_trajectory_declaration() -> None:
    from formation_mj.simulation import Sample
    from formation_mj.trajectory import LAYOUT

    for key in SAMPLE_KEYS:
        assert Sample.unit(key) == LAYOUT[key].unit
    assert Sample.unit("leader_frame") == "m, m, rad"
    with pytest.raises(KeyError, match="not a sample key"):
        Sample.unit("nonsense")


def test_reset_with_a_seed_draws_the_start_again() -> None:
    """A scenario with start jitter: reset() gives the same start again, reset(seed=s) world j the
    start of seed s + j, and a run of that seed alone starts there too."""
    data = _data()
    data["start_jitter"] = {"position_m": 0.01, "heading_deg": 2.0, "robots": "all"}
    sc = parse_scenario(data, name="jittered")
    sim = Simulation(sc, plant="nominal", duration=0.5, seeds=[0, 1])
    first = sim.reset().pose.copy()
    assert not np.array_equal(first[0], first[1])
    assert np.array_equal(sim.reset().pose, first)
    again = sim.reset(seed=5).pose
    assert not np.array_equal(again, first)
    from dataclasses import replace

    alone = run(replace(sc, seed=6), plant="nominal", duration=0.5)
    assert np.array_equal(again[1], alone.trajectory["pose"][0])


def _external_only() -> dict:
    data = _data()
    del data["reference"]
    for r in data["robots"]:
        r["controller"] = "external"
        r.pop("follows", None), r.pop("l_d", None), r.pop("psi_d_deg", None)
    return data


@pytest.mark.parametrize("plant", PLANTS)
def test_robots_driven_only_by_the_caller(plant: str, tmp_path) -> None:
    """Three robots, none following, none with a law of ours: each drives the speed it is given
    (within the drive's tracking), the run records and writes its outputs."""
    sc = parse_scenario(_external_only(), name="external_only")
    sim = Simulation(sc, plant=plant, duration=2.0)
    sim.reset()
    speeds = {"leader": [0.1, 0.0], "f1": [0.05, 0.2], "f2": Command("velocity", np.array([0.0, -0.3]))}
    while not sim.done:
        sim.step(speeds)
    [res] = sim.result(out=tmp_path / "ext", rerun=tmp_path / "ext.rrd")
    assert (tmp_path / "ext.rrd").stat().st_size > 0
    assert res.ok, res.reason
    vel = res.trajectory["vel"][-50:]
    assert np.allclose(vel[:, 0, 0], 0.1, atol=5e-3)
    assert np.allclose(vel[:, 1, [0, 2]], [0.05, 0.2], atol=1e-2)
    assert np.allclose(vel[:, 2, 2], -0.3, atol=1e-2)
    assert (tmp_path / "ext" / "trajectory.npz").is_file() and (tmp_path / "ext" / "metrics.json").is_file()
    assert list(res.trajectory["controllers"]) == ["external"] * 3


def test_an_external_robot_cannot_run_without_commands() -> None:
    sc = parse_scenario(_external_only(), name="external_only")
    with pytest.raises(CommandError, match="'leader' is external and needs a command every step"):
        Simulation(sc, plant="nominal", duration=0.1).run()


@pytest.mark.parametrize(("commands", "message"), [
    ({"f9": [0.1, 0.0]}, "no robot named 'f9'; expected one of f1, f2, leader"),
    ({"f1": Command("acceleration", np.array([0.1, 0.0]))}, "robot 'f1' .*takes velocity commands here .*not acceleration"),
    ({"f1": [0.1, 0.0, 0.0]}, r"robot 'f1' .*expected a velocity command of 2 values, got shape \(3,\)"),
    ({"f1": [np.inf, 0.0]}, "robot 'f1' .*a non-finite velocity command"),
    ({"f1": np.zeros((3, 2))}, r"robot 'f1': expected values of shape \(width,\) or \(2, width\)"),
    ({"velocity": np.zeros((2, 2, 2))}, r"velocity commands: expected an array of shape \(2, 3, width\)"),
])
def test_bad_commands_raise_one_clear_error(commands: dict, message: str) -> None:
    sim = Simulation("triangle_line", plant="nominal", duration=0.1, seeds=[0, 1])
    sim.reset()
    with pytest.raises(CommandError, match=message):
        sim.step(commands)
    sim.step()  # nothing was applied: the Simulation goes on


def test_commands_by_kind_and_nan_rows() -> None:
    """(W, R, width) arrays by kind: a NaN row leaves that robot to its law; the others take theirs."""
    sim = Simulation("triangle_line", plant="nominal", duration=0.3, seeds=[0, 1])
    sim.reset()
    block = np.full((2, 3, 2), np.nan)
    block[1, 1] = (0.07, 0.0)  # f1 of world 1 only
    while not sim.done:
        sim.step({"velocity": block})
    a, b = sim.result()
    law_only = run("triangle_line", plant="nominal", duration=0.3)
    assert np.array_equal(a.trajectory["pose"], law_only.trajectory["pose"])
    assert np.allclose(b.trajectory["command"][:-1, 1, :2], (0.07, 0.0))
    assert np.array_equal(b.trajectory["command"][:, 0], law_only.trajectory["command"][:, 0], equal_nan=True)


def test_step_before_reset_and_after_the_end() -> None:
    sim = Simulation("triangle_line", plant="nominal", duration=0.05)
    with pytest.raises(RuntimeError, match="call reset"):
        sim.step()
    sim.run()
    with pytest.raises(RuntimeError, match="done"):
        sim.step()


def test_worlds_that_cannot_share_a_loop() -> None:
    with pytest.raises(ValueError, match="one plant, control period and duration"):
        Simulation(["triangle_line", "seed002_task1_string_circle"])


def _two_leaders() -> dict:
    """triangle_line with a second leader on a reference of its own, 1 m to the left, and f2
    following it."""
    data = _data()
    second = dict(data["robots"][0], name="leader2", pose=[0.0, 1.05, 0.0],
                  reference={"type": "line", "start": [0.0, 1.0], "heading": 0.0, "speed": 0.1})
    data["robots"].insert(1, second)
    data["robots"][3]["follows"] = "leader2"
    data["robots"][3]["pose"] = [-0.25, 0.88, -0.35]
    return data


@pytest.mark.parametrize("plant", PLANTS)
def test_two_leaders_on_their_own_references(plant: str, tmp_path) -> None:
    """Each leader tracks its own line (the second 1 m to the left), each follower holds its slot
    behind its own leader; the run records each leader's reference and writes a recording."""
    sc = parse_scenario(_two_leaders(), name="two_leaders")
    res = run(sc, plant=plant, duration=12.0, rerun=tmp_path / "two.rrd")
    assert res.ok, res.reason
    traj = res.trajectory
    ref = traj["robot_reference"]
    assert np.allclose(ref[:, 1, 1], 1.0) and np.allclose(ref[:, 0, 1], 0.0)  # each leader its own line
    assert np.array_equal(ref[:, 0], traj["reference"])  # the first leader is on the scenario's [reference]
    assert np.isnan(ref[:, 2:]).all()  # followers track no reference
    for name in ("leader", "leader2"):
        assert res.metrics["robots"][name]["tracking_error_final_m"] < 5e-3
    for name in ("f1", "f2"):
        assert res.metrics["robots"][name]["position_error_final_m"] < 5e-3
    assert (tmp_path / "two.rrd").stat().st_size > 0
    assert not res.metrics["collision"]


def test_two_leaders_on_the_scenario_reference_are_refused() -> None:
    from formation_mj.scenario.errors import ScenarioError

    data = _two_leaders()
    del data["robots"][1]["reference"]
    with pytest.raises(ScenarioError, match=r"robots\[1\].follows.*only one robot may lead on the scenario's"):
        parse_scenario(data, name="bad")
    data = _two_leaders()
    data["robots"][2]["reference"] = data["robots"][1]["reference"]
    with pytest.raises(ScenarioError, match=r"robots\[2\].reference.*only a leader"):
        parse_scenario(data, name="bad")


def test_open_ended_steps_past_the_duration() -> None:
    """Without a fixed end, the records grow past the scenario's duration; the first samples equal
    a fixed run's, and the result holds every sample stepped so far."""
    sim = Simulation("triangle_line", plant="nominal", duration=0.2, open_ended=True)
    sim.reset()
    for _ in range(45):  # 0.45 s: two growths of 21 samples
        sim.step()
    assert not sim.done
    [res] = sim.result()
    traj = res.trajectory
    assert len(traj["t"]) == 45 and np.allclose(traj["t"], np.arange(45) * 0.01)
    fixed = run("triangle_line", plant="nominal", duration=0.2).trajectory
    for key in ("pose", "command", "l", "robot_reference"):
        assert np.array_equal(traj[key][:21], fixed[key], equal_nan=True), key
    assert np.isfinite(traj["robot_reference"][:, 0]).all()  # the reference goes on past 0.2 s
    with pytest.raises(ValueError, match="no end to run to"):
        sim.run()


def test_open_ended_growth_is_held_to_the_budget(monkeypatch) -> None:
    from formation_mj import budget
    from formation_mj.scenario.errors import ScenarioError

    sim = Simulation("triangle_line", plant="nominal", duration=0.05, open_ended=True)
    sim.reset()
    monkeypatch.setattr(budget, "MAX_ROBOT_STEPS", 3 * 100)  # 3 robots, 0.1 s at 1 ms
    for _ in range(6):
        sim.step()
    with pytest.raises(ScenarioError, match="robot-steps"):
        for _ in range(20):
            sim.step()


def _jittered():
    data = _data()
    data["start_jitter"] = {"position_m": 0.01, "heading_deg": 2.0, "robots": "all"}
    return parse_scenario(data, name="jittered")


def _same_run(a, b) -> None:
    """Two results with the same trajectory, key by key, bit for bit."""
    assert a.trajectory.keys() == b.trajectory.keys()
    for key, value in a.trajectory.items():
        nan = np.issubdtype(np.asarray(value).dtype, np.floating)
        assert np.array_equal(value, b.trajectory[key], equal_nan=nan), key


@pytest.mark.parametrize("plant", PLANTS)
def test_a_reset_of_some_worlds_leaves_the_others_as_they_were(plant: str) -> None:
    """8 worlds of one loop; 3 of them are reset with a new seed halfway. The other 5 end bit for bit
    as without the reset; each reset world starts its own episode at its own time 0 and runs it to
    its end, its reference sampled from its own start: the run alone of its new seed."""
    from dataclasses import replace

    sc, duration, seeds = _jittered(), 0.6, list(range(8))
    plain = Simulation(sc, plant=plant, duration=duration, seeds=seeds)
    plain.reset()
    plain.run()
    sim = Simulation(sc, plant=plant, duration=duration, seeds=seeds)
    sim.reset()
    for _ in range(25):
        sim.step()
    sample = sim.reset(seed=100, worlds=[1, 4, 6])
    reset = [1, 4, 6]
    assert np.array_equal(sample.t[reset], np.zeros(3))
    assert np.allclose(sample.t[[0, 2, 3, 5, 7]], 25 * sc.control_period)
    steps = 0
    while not sim.done:
        sim.step()
        steps += 1
    assert steps == round(duration / sc.control_period) + 1  # the reset worlds' whole episode, its last instant too
    ended = sim.result()
    for j, (res, before) in enumerate(zip(ended, plain.result(), strict=True)):
        if j in reset:
            _same_run(res, run(replace(sc, seed=100 + j), plant=plant, duration=duration))
        else:
            _same_run(res, before)
    assert sim.statuses == ["ok"] * 8


def test_after_a_partial_reset_only_the_live_worlds_step_and_take_commands() -> None:
    """Once the worlds that were not reset reach their end, stepping goes on for the reset ones; an
    external robot of an ended world needs no command, and each world's time is its own."""
    data = _external_only()
    sim = Simulation(parse_scenario(data, name="own"), plant="nominal", duration=0.1, seeds=[0, 1])
    hold = np.array([0.05, 0.0])
    names = sim.reset().names[0]
    for _ in range(4):
        sim.step({n: hold for n in names})
    sim.reset(worlds=[1])
    for _ in range(7):  # world 0 records its last instant (its 11th step), world 1 is at 7 steps
        sample = sim.step({n: hold for n in names})
    assert np.allclose(sample.t, [0.1, 0.07])
    sample = sim.step({n: np.array([[np.nan, np.nan], [0.05, 0.0]]) for n in names})  # world 0 ended
    assert np.allclose(sample.t, [0.1, 0.08])
    with pytest.raises(CommandError, match=r"world 1\) is external"):
        sim.step({})


def test_bad_partial_resets() -> None:
    sim = Simulation("triangle_line", plant="nominal", duration=0.05, seeds=[0, 1])
    with pytest.raises(ValueError, match="first reset"):
        sim.reset(worlds=[0])
    sim.reset()
    with pytest.raises(ValueError, match="world 2 does not exist"):
        sim.reset(worlds=[2])
    assert np.array_equal(sim.reset(worlds=[]).t, [0.0, 0.0])
