"""Safety in every result: footprints, clearance, contacts on both plants, exit 4 (README "Safety")."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from formation_mj.batch_cli import EXIT_COLLISION
from formation_mj.cli import main
from formation_mj.footprint import Footprint, box, convex_hull, disc, signed_distance, union
from formation_mj.runner import as_scenario, prepare
from formation_mj.safety import Bodies, annotate, contact_metrics

ROOT = Path(__file__).resolve().parents[1]

# A follower whose slot (l_d = 2 cm straight behind the leader, look-ahead d = 6 cm) puts its
# centre 8 cm behind the leader's: the 4.5 cm chassis overlap by 1 cm there, so the two must meet.
MEET = """
name = "meet"
duration_s = 3.0
[arena]
half_size_m = [3.0, 3.0]
[reference]
type = "line"
start = [0.0, 0.0]
heading = 0.0
speed = 0.1
[[robots]]
name = "leader"
type = "diffdrive"
preset = "seed004"
pose = [0.0, 0.0, 0.0]
controller = "kanayama"
[[robots]]
name = "f1"
type = "diffdrive"
preset = "seed004"
pose = [-0.3, 0.0, 0.0]
follows = "leader"
l_d = {l_d}
psi_d_deg = 180.0
controller = "l_psi_fl"
{extra}
"""
OVERLAP_M = 2 * 0.045 - (0.02 + 0.06)  # footprint overlap at the slot: 1 cm


def write(tmp: Path, name: str, l_d: float = 0.02, extra: str = "") -> Path:
    path = tmp / f"{name}.toml"
    path.write_text(MEET.format(l_d=l_d, extra=extra))
    return path


# -- footprint geometry against closed forms -------------------------------------------------------
def sd(a: Footprint, pa, b: Footprint, pb) -> np.ndarray:
    return signed_distance(a.placed(pa), a.radius, b.placed(pb), b.radius)


def test_two_discs_clearance_is_centre_distance_minus_radii():
    a, b = disc((0, 0), 0.3), disc((0.1, 0), 0.2)  # b's centre 0.1 m ahead of its origin
    poses_b = np.array([[2.0, 0.0, 0.0], [0.5, 0.0, np.pi], [0.0, 0.55, -np.pi / 2]])
    centres = poses_b[:, :2] + 0.1 * np.column_stack([np.cos(poses_b[:, 2]), np.sin(poses_b[:, 2])])
    expected = np.hypot(*centres.T) - 0.5
    got = sd(a, np.zeros((3, 3)), b, poses_b)
    assert np.allclose(got, expected, atol=1e-12)
    assert got[0] > 0 and got[1] < 0 and got[2] < 0  # separated; overlapping (minus the depth)


def test_two_squares_separated_overlapping_and_corner_on():
    a = box((0, 0), (1, 1))
    assert sd(a, [0, 0, 0], box((3, 0.5), (0.5, 0.5)), [0, 0, 0]) == pytest.approx([1.5])
    assert sd(a, [0, 0, 0], box((1.5, 0.2), (1, 1)), [0, 0, 0]) == pytest.approx([-0.5])  # depth: the x overlap
    # a square turned 45 deg at (3, 3): its nearest edge is the line x + y = 6 - sqrt(2)
    assert sd(a, [0, 0, 0], a, [3, 3, np.pi / 4]) == pytest.approx([(6 - np.sqrt(2) - 2) / np.sqrt(2)])
    # corner to corner along the diagonal: |(2.5, 2.5) - (1, 1)|
    assert sd(a, [0, 0, 0], a, [3.5, 3.5, 0]) == pytest.approx([1.5 * np.sqrt(2)])


def test_disc_and_square():
    sq, d = box((0, 0), (1, 1)), disc((0, 0), 0.5)
    assert sd(sq, [0, 0, 0], d, [3, 0, 0]) == pytest.approx([1.5])  # face
    assert sd(sq, [0, 0, 0], d, [3, 3, 0]) == pytest.approx([2 * np.sqrt(2) - 0.5])  # corner
    assert sd(sq, [0, 0, 0], d, [0.8, 0, 0]) == pytest.approx([-0.7])  # centre inside: 0.2 to the face + r


def test_nan_pose_gives_nan_clearance():
    d = disc((0, 0), 0.1)
    assert np.isnan(sd(d, [[np.nan, 0, 0]], d, [[1, 0, 0]])).all()


def test_outline_drops_inner_pieces_and_hulls_the_rest():
    assert union([disc((0, 0), 0.05), disc((-0.04, 0), 0.008)]).radius == 0.05  # a caster inside its chassis
    both = union([box((0, 0), (1, 1)), disc((2, 0), 0.5)])
    assert both.radius == 0 and both.vertices[:, 0].max() >= 2.5 and both.vertices[:, 0].max() < 2.5 * 1.002
    hull = convex_hull(np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5], [0.5, 0]]))
    assert len(hull) == 4 and np.cross(hull[1] - hull[0], hull[2] - hull[1]) > 0  # counter-clockwise


def test_footprints_come_from_the_chassis_geoms():
    diff = prepare(as_scenario(ROOT / "scenarios/seed004_triangle_line.toml")).params[0].footprint
    assert diff.radius == pytest.approx(0.045) and np.allclose(diff.vertices, [[0, 0]])  # the caster is not in it
    car = prepare(as_scenario(ROOT / "scenarios/seed003_type11_pair.toml")).params[0].footprint
    assert car.radius == pytest.approx(0.17) and np.allclose(car.vertices, [[0.125, 0]], atol=1e-12)


def test_categories_pairs_and_times_from_footprint_overlap():
    """Nominal-plant contact: robot 0 crosses an obstacle box, robot 1 reaches a wall."""
    bodies = Bodies(("r0", "r1", "post", "wall_0"), ("robot", "robot", "obstacle", "wall"),
                    (disc((0, 0), 0.1), disc((0, 0), 0.1), box((1, 0), (0.2, 0.2)), box((0, 2), (3, 0.02))),
                    ((), (), (), ()))
    t = np.arange(5) * 0.5
    pose = np.zeros((5, 2, 3))
    pose[:, 0, 0] = [0.0, 0.5, 0.75, 1.0, 0.0]  # overlaps the box at 0.75 (5 cm) and 1.0 (30 cm)
    pose[:, 1] = [-1.0, 1.5, 0.0]
    pose[2:, 1, 1] = [1.9, 1.85, 1.5]  # the wall's inner face is y = 1.98: 2 cm into it at 1.0 s
    traj = {"t": t, "pose": pose}
    annotate(traj, bodies, footprint_contacts=True)
    m = contact_metrics(traj)
    assert m["collision"] and m["contacts"]["robot_robot"]["steps"] == 0
    ob = m["contacts"]["robot_obstacle"]
    assert (ob["steps"], ob["first_t_s"], ob["last_t_s"]) == (2, 1.0, 1.5)
    assert ob["pairs"] == [{"a": "r0", "b": "post", "steps": 2, "first_t_s": 1.0, "last_t_s": 1.5,
                            "max_penetration_m": pytest.approx(0.3)}]
    wall = m["contacts"]["robot_wall"]
    assert [(p["a"], p["b"]) for p in wall["pairs"]] == [("r1", "wall_0")]
    assert (wall["steps"], wall["first_t_s"], wall["max_penetration_m"]) == (1, 1.0, pytest.approx(0.02))
    assert traj["obstacle_contacts"].tolist() == [0, 0, 2, 1, 0]
    assert traj["min_clearance_m"][3] == pytest.approx(-0.3)


def test_no_contact_is_no_collision():
    bodies = Bodies(("a", "b"), ("robot", "robot"), (disc((0, 0), 0.1), disc((0, 0), 0.1)), ((), ()))
    traj = {"t": np.arange(3.0), "pose": np.array([[[0, 0, 0], [x, 0, 0]] for x in (1.0, 0.5, 0.21)], float)}
    annotate(traj, bodies, footprint_contacts=True)
    m = contact_metrics(traj)
    assert not m["collision"] and m["min_clearance_m"] == pytest.approx(0.01)
    assert traj["robot_contacts"].tolist() == [0, 0, 0]


# -- the meet scenario through `run` ----------------------------------------------------------------
@pytest.fixture(scope="module")
def meet(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("meet")
    return tmp, write(tmp, "meet")


@pytest.mark.parametrize("plant", ["mujoco", "nominal"])
def test_meet_run_reports_the_contact_and_exits_4_with_the_flag(meet, plant, capsys):
    tmp, path = meet
    out = tmp / f"run_{plant}"
    assert main(["run", str(path), "--plant", plant, "--quiet", "--out", str(out)]) == 0
    line = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("COLLISION:")]
    assert len(line) == 1 and "leader-f1" in line[0]
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == "ok" and m["collision"] is True and m["expected_contact"] is None
    rr = m["contacts"]["robot_robot"]
    assert [(p["a"], p["b"]) for p in rr["pairs"]] == [("leader", "f1")]
    assert 1.0 < rr["first_t_s"] < 2.5 and rr["last_t_s"] == pytest.approx(3.0)
    if plant == "nominal":  # the footprints overlap as deep as the slot puts them (still settling at 3 s)
        assert rr["max_penetration_m"] == pytest.approx(OVERLAP_M, abs=1e-3)
    else:  # MuJoCo's contact holds the chassis apart: shallow penetration, the follower pushes
        assert 0 < rr["max_penetration_m"] < 2e-3
    tr = np.load(out / "trajectory.npz")
    assert (tr["robot_contacts"] > 0).sum() == rr["steps"]
    assert main(["run", str(path), "--plant", plant, "--quiet", "--out", str(out), "--fail-on-collision"]) == EXIT_COLLISION


@pytest.mark.parametrize("plant", ["mujoco", "nominal"])
def test_reported_clearance_equals_the_clearance_of_the_npz_poses(meet, plant):
    tmp, path = meet
    out = tmp / f"clear_{plant}"
    assert main(["run", str(path), "--plant", plant, "--quiet", "--out", str(out)]) == 0
    m = json.loads((out / "metrics.json").read_text())
    tr = np.load(out / "trajectory.npz")
    params = prepare(as_scenario(path)).params
    # the diff-drive footprint is one disc: centre distance minus the two radii
    centres = [tr["pose"][:, i, :2] + p.footprint.vertices[0] for i, p in enumerate(params)]
    expected = np.hypot(*(centres[0] - centres[1]).T) - sum(p.footprint.radius for p in params)
    assert np.allclose(tr["min_clearance_m"], expected, rtol=0, atol=1e-12)
    assert m["min_clearance_m"] == pytest.approx(expected.min(), abs=1e-12)


def test_far_slot_does_not_collide(tmp_path):
    path = write(tmp_path, "apart", l_d=0.15)
    out = tmp_path / "run"
    assert main(["run", str(path), "--plant", "mujoco", "--quiet", "--out", str(out), "--fail-on-collision"]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["collision"] is False and m["contacts"]["robot_robot"]["steps"] == 0 and m["min_clearance_m"] > 0.03


def test_expected_contact_keeps_the_flag_but_not_exit_4(tmp_path):
    path = write(tmp_path, "pushing", extra='[safety]\nexpected_contact = "the follower is meant to push"')
    out = tmp_path / "run"
    assert main(["run", str(path), "--plant", "nominal", "--quiet", "--out", str(out), "--fail-on-collision"]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["collision"] is True and m["expected_contact"] == "the follower is meant to push"


def test_scenario_key_fail_on_collision_exits_4(tmp_path):
    path = write(tmp_path, "strict", extra="[safety]\nfail_on_collision = true")
    assert main(["run", str(path), "--plant", "nominal", "--quiet", "--out", str(tmp_path / "run")]) == EXIT_COLLISION


@pytest.mark.parametrize("extra, key", [('[safety]\nexpected_contact = " "', "safety.expected_contact"),
                                        ('[safety]\nfail_on_collision = "yes"', "safety.fail_on_collision"),
                                        ("[safety]\nfail_on_contact = true", "safety")])
def test_bad_safety_keys_exit_2(tmp_path, capsys, extra, key):
    path = write(tmp_path, "bad", extra=extra)
    assert main(["run", str(path), "--quiet", "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {path}: {key}") and "Traceback" not in err[0]


# -- compare ---------------------------------------------------------------------------------------
def test_compare_exits_4_with_the_flag_and_tables_flag_the_row(tmp_path):
    meet_path, apart = write(tmp_path, "meet"), write(tmp_path, "apart", l_d=0.15)
    out = tmp_path / "cmp"
    args = ["compare", str(meet_path), str(apart), "--jobs", "1", "--quiet", "--out", str(out)]
    for plant in ("mujoco", "nominal"):
        assert main([*args, "--plant", plant]) == 0
        assert main([*args, "--plant", plant, "--fail-on-collision"]) == EXIT_COLLISION
        rows = (out / "results.csv").read_text().splitlines()
        header = rows[0].split(",")
        col = header.index("collision")
        assert [r.split(",")[col] for r in rows[1:]] == ["true", "false"]
        results, report = (out / "results.md").read_text(), (out / "report.md").read_text()
        assert "| collision | **1/1** |" in results and "| collision | 0/1 |" in results
        assert "## Contacts" in report and "leader-f1" in report and "apart" not in report.split("## Contacts")[1]


def test_compare_of_expected_contact_only_exits_0(tmp_path):
    path = write(tmp_path, "pushing", extra='[safety]\nexpected_contact = "the follower is meant to push"')
    out = tmp_path / "cmp"
    assert main(["compare", str(path), "--plant", "nominal", "--jobs", "1", "--quiet", "--out", str(out),
                 "--fail-on-collision"]) == 0
    assert "| collision | **1/1** (expected) |" in (out / "results.md").read_text()


def test_ci_runs_every_shipped_scenario_on_both_plants_failing_on_collision():
    """.ci/run's safety line: every shipped scenario, full length, both plants, exit 4 on an
    undeclared contact (and `set -e` makes CI fail then); the compare tests above show exit 4."""
    line = [ln for ln in (ROOT / ".ci/run").read_text().splitlines() if "--fail-on-collision" in ln]
    assert len(line) == 1
    assert "for plant in mujoco nominal" in line[0] and "scenarios/*.toml" in line[0] and "--duration" not in line[0]
