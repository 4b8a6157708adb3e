"""End to end in MuJoCo: the shipped formation scenarios converge as the l-psi law's theory says."""

from pathlib import Path

import numpy as np
import pytest

from formation_mj.metrics import decay_rate
from formation_mj.runner import run

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


@pytest.fixture(scope="module", params=["triangle_line.toml", "omni_wedge_line.toml"])
def result(request, tmp_path_factory):
    out = tmp_path_factory.mktemp(request.param.split(".")[0])
    return run(SCENARIOS / request.param, out=out)


def test_run_is_ok_and_writes_outputs(result):
    assert result.ok, result.reason
    assert (result.out / "metrics.json").is_file()
    assert (result.out / "trajectory.npz").is_file()


def test_followers_reach_their_slots(result):
    for name, m in result.metrics["robots"].items():
        if m["role"] == "follower":
            assert m["position_error_final_m"] <= 0.005, name


def test_distance_error_decays_at_alpha1(result):
    alpha1 = result.scenario.controllers["l_psi_fl"]["alpha1"]
    traj = result.trajectory
    for i, r in enumerate(result.scenario.robots):
        if r.follows is None:
            continue
        e = traj["distance_error"][:, i]
        assert abs(e[0]) > 0.03, "the start must have a sizeable distance error for the fit to mean anything"
        rate = decay_rate(traj["t"], e)
        assert rate == pytest.approx(alpha1, rel=0.2), r.name


def test_leader_tracks_its_reference(result):
    leader = result.metrics["robots"]["leader"]
    assert leader["tracking_error_rms_m"] <= 0.02


def test_start_offsets_are_as_specified(result):
    traj = result.trajectory
    assert traj["tracking_error"][0] == pytest.approx(0.05, abs=1e-3)  # leader 5 cm off its line
    for i, r in enumerate(result.scenario.robots):
        if r.follows is not None:
            assert traj["position_error"][0, i] >= 0.10
            heading_error = abs(np.angle(np.exp(1j * (traj["pose"][0, i, 2] - traj["pose"][0, 0, 2]))))
            assert heading_error >= 0.3
