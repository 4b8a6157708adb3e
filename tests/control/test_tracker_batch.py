"""Seed 004's trackers and seed 001's SMC on arrays: a robot's numbers never depend on the others
in its block, so a batch of three robots is bit for bit three batches of one (issue #18)."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import make_diffdrive

from formation_mj.control.base import BatchLaw, BatchObservation, ReferenceSample, StepLaws, batch_law
from formation_mj.control.controllers import get_controller

DT, STEPS = 0.02, 60
# three robots of one law, each with its own gains (the first the defaults)
GAINS = {
    "dynamic_fl": ({}, {"k_p1": 3.0, "k_d2": 5.0}, {"xi_min": 0.05}),
    "dynamic_static_fl": ({}, {"blend_time": 0.0}, {"v_sw": 0.001, "xi_on": 0.05, "k_x": 3.0}),
    "samson_nti": ({}, {"zeta": 0.5}, {"b": 40.0}),
    "gao_smc": ({}, {"boundary_layer": 0.05}, {"k1": 8.0, "f2": 1.0}),
}
START = np.array([[0.00, 0.02, 0.1], [-0.05, -0.03, -0.2], [0.04, 0.00, 0.4]])  # (x, y, theta) per robot
SLOTS = np.array([[0.5, np.pi, 0.0, 0.0], [0.6, 2.6, 0.01, 0.1], [0.4, -2.5, 0.0, -0.2]])  # gao_smc's followers
LIMITS = {"velocity": np.array([0.5, 3.0]), "acceleration": np.array([2.0, 10.0])}  # clipped: `applied` sees it


def reference(t: float) -> ReferenceSample:
    """Along +x at 0.2 m/s, slowed to 5 mm/s over [0.3, 0.7) s: DSFL switches to its static law and back."""
    v = 0.005 if 0.3 <= t < 0.7 else 0.2
    return ReferenceSample(np.array([0.2 * t, 0.0]), np.array([v, 0.0]), np.zeros(2), 0.0, v, 0.0)


def leader_row(t: float) -> np.ndarray:
    """A leader on a circle of radius 1 m at 0.3 m/s: (x, y, theta, u, w, omega, a, alpha)."""
    w = 0.3
    return np.array([np.sin(w * t), 1.0 - np.cos(w * t), w * t, 0.3, 0.0, w, 0.0, 0.0])


def closed_loop(name: str, rows: list[int]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The robots `rows` as one block, each driven by its clipped commands (unicycle, explicit Euler).

    Returns:
        (STEPS, n, 2) commands after the limits, and each signal's (STEPS, n) diagnostics.
    """
    laws = [get_controller(name)(make_diffdrive(d=0.06), GAINS[name][j], control_period=DT) for j in rows]
    block: BatchLaw = batch_law(laws)
    assert not isinstance(block, StepLaws)  # the law's own array form
    leader = get_controller(name).role == "leader"
    state = np.zeros((len(rows), 8))
    state[:, :3] = START[rows]
    commands, diags = [], []
    for k in range(STEPS):
        t = k * DT
        obs = (BatchObservation(t, state.copy(), reference=reference(t)) if leader else
               BatchObservation(t, state.copy(), np.tile(leader_row(t), (len(rows), 1)), SLOTS[rows]))
        if k == 0:
            block.reset_rows(obs)
        lim = LIMITS[block.command_kind]
        values = np.clip(block.step_rows(obs), -lim, lim)
        block.applied_rows(values)
        commands.append(values)
        diags.append({s: np.array(v, copy=True) for s, v in block.diagnostics_rows().items()})
        state = advance(state, values, block.command_kind)
    return np.array(commands), {s: np.array([d[s] for d in diags]) for s in diags[0]}


def advance(state: np.ndarray, values: np.ndarray, kind: str) -> np.ndarray:
    """One step of unicycles under velocity (v, w) or acceleration (a, beta) commands."""
    new = state.copy()
    v, w = (values[:, 0], values[:, 1]) if kind == "velocity" else (state[:, 3] + DT * values[:, 0],
                                                                     state[:, 5] + DT * values[:, 1])
    new[:, 0] += DT * v * np.cos(state[:, 2])
    new[:, 1] += DT * v * np.sin(state[:, 2])
    new[:, 2] += DT * w
    new[:, 6], new[:, 7] = (v - state[:, 3]) / DT, (w - state[:, 5]) / DT
    new[:, 3], new[:, 5] = v, w
    return new


@pytest.mark.parametrize("name", GAINS)
def test_batch_of_three_is_three_batches_of_one(name: str) -> None:
    together, diag = closed_loop(name, [0, 1, 2])
    assert np.isfinite(together).all() and np.ptp(together[:, :, 1], axis=0).min() > 0.0  # every robot steered
    for j in range(3):
        alone, diag_alone = closed_loop(name, [j])
        assert np.array_equal(together[:, j], alone[:, 0])
        assert diag.keys() == diag_alone.keys() == set(get_controller(name).signals)
        for s in diag:
            assert np.array_equal(diag[s][:, j], diag_alone[s][:, 0], equal_nan=True), s


def test_dsfl_rows_switch_modes_on_their_own() -> None:
    # Row 2 switches at a lower reference speed than 5 mm/s, so it stays dynamic while rows 0 and 1 go static.
    _, diag = closed_loop("dynamic_static_fl", [0, 1, 2])
    mode = diag["mode"]
    assert (mode == 0.0).any() and (mode == 1.0).any()
    assert (mode[:, :2] == 0.0).any() and np.all(mode[:, 2] == 1.0)
