"""The check of all filtered worlds at once (cbf/screen.py): a pair passes exactly where the
first-order barrier condition 2 dp . (p_i' - p_j') >= -gamma h holds (a closing speed below
gamma (L^2 - D^2) / (2 L) at distance L), and a loop that checks its worlds together gives, bit
for bit, what each world's own filter gives alone on runs where the filter acts."""

from __future__ import annotations

import numpy as np
import pytest
import tomllib

from formation_mj import Simulation
from formation_mj.cbf import screen
from formation_mj.cbf.points import FIRST
from formation_mj.cbf.world_filter import WorldFilter
from formation_mj.resources import scenario_dir
from formation_mj.scenario.schema import parse_scenario
from tests.helpers import make_diffdrive

GAIN, DIST = 2.0, 0.3  # 1/s, m


def _pair(gap: float, closing: float, *, decentralised: bool = False, walls: tuple[float, float] | None = None):
    """Two diff-drive robots on the x axis `gap` apart (barrier points on their axles, d = 0),
    commanded towards each other at `closing` / 2 each."""
    p = make_diffdrive("a")
    safe = np.array([[np.nan, DIST], [DIST, np.nan]])
    f = WorldFilter([p, p], np.zeros(2), np.ones(2, bool), safe, [], walls, np.full(2, 0.1), GAIN, 0.01,
                    decentralised=decentralised)
    lay = screen.layout([(range(2), f)])
    rows = np.array([[-gap / 2, 0.0, 0.0, 0, 0, 0, 0, 0], [gap / 2, 0.0, np.pi, 0, 0, 0, 0, 0]], float)
    u = np.array([[closing / 2, 0.0, 0.0], [closing / 2, 0.0, 0.0]])
    widths, level = np.full(2, 2), np.full(2, FIRST)
    return lay, rows, u, widths, level


@pytest.mark.parametrize("decentralised", [False, True])
def test_a_pair_passes_below_the_closing_speed_the_barrier_allows_and_not_above(decentralised: bool) -> None:
    gap = 0.5
    limit = GAIN * (gap * gap - DIST * DIST) / (2 * gap)  # the first-order condition, solved for the speed
    for closing, ok in ((0.99 * limit, True), (1.01 * limit, False), (-0.2, True)):
        lay, rows, u, widths, level = _pair(gap, closing, decentralised=decentralised)
        got = screen.passing(lay, rows, u, widths, level, np.zeros((2, 3)), np.zeros(2, int))
        assert got.tolist() == [ok], (closing, limit)


def test_the_drive_lag_and_the_walls_count() -> None:
    """A pair at rest whose last commands asked for motion apart it did not make (a lag that
    closes on the other robot) fails; so does a robot commanded into a wall it is near."""
    lay, rows, u, widths, level = _pair(0.5, 0.0)
    last = np.array([[-1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])  # backing away at 1 m/s asked; they stand still
    assert screen.passing(lay, rows, u, widths, level, last, np.full(2, 2)).tolist() == [False]
    assert screen.passing(lay, rows, u, widths, level, last, np.zeros(2, int)).tolist() == [True]
    lay, rows, u, widths, level = _pair(0.5, 0.0, walls=(0.5, 5.0))  # walls at x = +-0.5: each 0.15 m from one
    u[:, 0] = -1.0  # both back into the wall behind them at 1 m/s: h = 0.15, -gamma h = -0.3 > -1
    assert screen.passing(lay, rows, u, widths, level, np.zeros((2, 3)), np.zeros(2, int)).tolist() == [False]
    u[:, 0] = -0.2
    assert screen.passing(lay, rows, u, widths, level, np.zeros((2, 3)), np.zeros(2, int)).tolist() == [True]


@pytest.mark.parametrize("decentralised", [False, True])
def test_the_screen_never_passes_a_pair_the_exact_check_refuses_with_points_ahead(decentralised: bool) -> None:
    """Random pairs of unicycles with barrier points ahead of their axles (the heading-aware pair
    barrier, docs/safety-filter.md §2a) near each other: whatever the screen passes, the world's own
    exact check passes too, and both agree wherever the margin is not within rounding."""
    from formation_mj.cbf.barriers import columns, shared, world_rows
    from formation_mj.cbf.points import point

    rng = np.random.default_rng(7)
    p = make_diffdrive("a")
    d = 0.05
    agree = passed = 0
    for _ in range(400):
        safe = np.array([[np.nan, DIST], [DIST, np.nan]])
        f = WorldFilter([p, p], np.full(2, d), np.ones(2, bool), safe, [], None, np.full(2, 0.1), GAIN, 0.01,
                        decentralised=decentralised)
        lay = screen.layout([(range(2), f)])
        rows = np.zeros((2, 8))
        rows[:, :2] = rng.uniform(-0.3, 0.3, (2, 2))
        rows[:, 2] = rng.uniform(-np.pi, np.pi, 2)
        rows[:, 3], rows[:, 5] = rng.uniform(-0.3, 0.3, 2), rng.uniform(-2, 2, 2)
        u = np.zeros((2, 3))
        u[:, 0], u[:, 1] = rng.uniform(-0.3, 0.3, 2), rng.uniform(-2, 2, 2)
        got = bool(screen.passing(lay, rows, u, np.full(2, 2), np.full(2, FIRST), np.zeros((2, 3)), np.zeros(2, int))[0])
        points = [point(p, "velocity", 2, rows[k], d) for k in range(2)]
        rows_ = world_rows(points, safe, GAIN, np.zeros((2, 2)), [], None, np.full(2, 0.1))
        cols = columns(points)
        if decentralised:
            rows_ = shared(rows_, cols)
        margin = rows_.G @ np.concatenate([u[0, :2], u[1, :2]]) - rows_.b
        exact = bool((margin >= 0).all())
        assert exact or not got, (rows, u, margin)
        agree += got == exact or abs(margin).min() < 1e-6
        passed += got
    assert agree == 400 and 50 < passed < 350  # both outcomes drawn


def _swap(duration: float, **settings) -> dict:
    data = tomllib.loads((scenario_dir() / "swap_circle6.toml").read_text())
    data["duration_s"] = duration
    data["safety"]["filter"].update(settings)
    data["start_jitter"] = {"position_m": 0.01}
    return data


def _run(data: dict, plant: str, seeds: list[int]) -> list:
    sim = Simulation(parse_scenario(data, name=data["name"]), plant=plant, seeds=seeds)
    sim.reset()
    while not sim.done:
        sim.step()
    return sim.result()


@pytest.mark.parametrize(("settings", "plant"), [({}, "mujoco"), ({"form": "decentralised"}, "mujoco"),
                                                 ({"turn_deg": 10.0}, "nominal")])
def test_worlds_checked_together_are_each_world_through_its_own_filter(monkeypatch, settings, plant) -> None:
    """swap_circle6 (six robots meet at the centre) in three jittered worlds: with the common check,
    and with every world sent through its own filter at every step, the runs agree bit for bit."""
    data = _swap(7.0, **settings)
    together = _run(data, plant, [0, 1, 2])
    calls = []
    real = screen.passing

    def counted(*args):
        ok = real(*args)
        calls.append(ok.copy())
        return ok

    monkeypatch.setattr("formation_mj.sim.safety_filter.passing", counted)
    _run(data, plant, [0, 1, 2])
    passed = np.array(calls)
    assert 0.3 < passed.mean() < 1.0  # the check passed many world-steps, not all: the filter acted
    monkeypatch.setattr("formation_mj.sim.safety_filter.passing", lambda *a: np.zeros(3, bool))
    alone = _run(data, plant, [0, 1, 2])
    for a, b in zip(together, alone, strict=True):
        assert a.trajectory["filter_changed"].any()
        for key in ("pose", "command", "filter_changed", "filter_deviation", "filter_deviation_acc", "filter_fallback"):
            assert np.array_equal(a.trajectory[key], b.trajectory[key], equal_nan=True), key
