"""The public API and examples/: a user's law, preset and reference registered from plugin files
(and entry points), run on both plants and through `compare`; plugin mistakes are clear errors.

Physics checked: the example law without feed-forward lags a straight leader by exactly
v_L / k_l (examples/proportional_lpsi.py docstring); l_psi_fl's errors in the Python-built V
decay at alpha, so the settling time is ln(e0 / 5 mm) / alpha; the figure-eight reference's
heading, speed and yaw rate are those of its own derivatives.
"""

from __future__ import annotations

import csv
import importlib.util
import math
import subprocess
import sys
import textwrap
from pathlib import Path
from types import ModuleType
from typing import ClassVar

import numpy as np
import pytest

from formation_mj import api, plugins
from formation_mj.cli import main
from formation_mj.control import controllers
from formation_mj.registry import Registry
from formation_mj.scenario import profiles

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
LAW_PLUGIN = EXAMPLES / "proportional_lpsi.py"
PRESET_PLUGIN = EXAMPLES / "custom_preset_reference.py"
TRIANGLE = ROOT / "scenarios" / "triangle_line.toml"


def example(name: str) -> ModuleType:
    """An example script that registers nothing, imported under its own name."""
    spec = importlib.util.spec_from_file_location(f"example_{name}", EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def law_module():
    """The example law, loaded the way `--plugin` loads it (once per process)."""
    return api.load_plugins([LAW_PLUGIN])[0]


@pytest.fixture(scope="module")
def recorder(law_module):
    """The example law, recording every Observation it is given and the command it returned."""

    class Recorder(law_module.ProportionalLPsi):
        seen: ClassVar[dict[str, list]] = {}  # robot -> [(obs, command)]

        def step(self, obs):
            cmd = super().step(obs)
            self.seen.setdefault(self.params.name, []).append((obs, cmd))
            return cmd

    if "api_test_recorder" not in controllers.CONTROLLERS:
        api.register_controller("api_test_recorder")(Recorder)
    return controllers.CONTROLLERS["api_test_recorder"]


def behind_a_line_leader(law: str, *, speed: float = 0.1, l_d: float = 0.3, duration: float = 6.0,
                         gains: dict | None = None) -> dict:
    """A leader on a straight line, one follower straight behind it (psi_d = pi), on its slot at rest."""
    d = 0.05  # the default diffdrive preset's look-ahead
    return {
        "duration_s": duration, "control_period_s": 0.01, "metrics_from_s": duration / 2,
        "reference": {"type": "line", "start": [0.0, 0.0], "heading": 0.0, "speed": speed},
        "robots": [
            {"name": "leader", "type": "diffdrive", "pose": [0.0, 0.0, 0.0], "controller": "kanayama"},
            {"name": "f1", "type": "diffdrive", "pose": [-l_d - d, 0.0, 0.0], "follows": "leader", "l_d": l_d,
             "psi_d": math.pi, "controller": law, "gains": gains or {}},
        ],
    }


# -- the example law -----------------------------------------------------------------------------


def test_the_law_receives_what_the_api_documents_and_returns_its_function(recorder, law_module):
    import tomllib

    data = tomllib.loads(TRIANGLE.read_text())
    for robot in data["robots"][1:]:
        robot["controller"] = "api_test_recorder"
    data["robots"][1]["gains"] = {"k_psi": 1.5}  # the robot's own gains win over the law's table
    data["controllers"]["api_test_recorder"] = {"k_l": 3.0}
    sc = api.parse_scenario(data, name="api_observation")
    recorder.seen.clear()
    res = api.run(sc, duration=0.5, plant="mujoco")
    assert res.ok, res.reason
    traj, names = res.trajectory, [r.name for r in sc.robots]
    gains = {"f1": {"k_l": 3.0, "k_psi": 1.5}, "f2": {"k_l": 3.0, "k_psi": 2.0}}
    for robot in ("f1", "f2"):
        i, lead = names.index(robot), names.index("leader")
        steps = recorder.seen[robot]
        assert len(steps) == len(traj["t"])  # one step per control instant, the first included
        d = float(traj["lookahead"][i])
        for k in (0, 1, len(steps) // 2, len(steps) - 1):
            obs, cmd = steps[k]
            assert obs.t == pytest.approx(traj["t"][k], abs=1e-12)
            # no sensor or radio options: what the law sees is the recorded truth
            np.testing.assert_allclose([obs.own.x, obs.own.y, obs.own.theta], traj["pose"][k, i], atol=1e-12)
            np.testing.assert_allclose([obs.own.u, obs.own.w, obs.own.omega], traj["vel"][k, i], atol=1e-12)
            np.testing.assert_allclose([obs.leader.x, obs.leader.y, obs.leader.theta], traj["pose"][k, lead],
                                       atol=1e-12)
            assert isinstance(obs.goal, api.FormationSlot) and obs.goal.leader == "leader"
            assert (obs.goal.l_d, obs.goal.psi_d) == pytest.approx((traj["l_d"][k, i], traj["psi_d"][k, i]))
            assert set(obs.neighbours) == set(names) - {robot} and obs.obstacles == () and obs.reference is None
            # the recorded command is the law's function of the recorded state (no limits on v, omega)
            direct = law_module.proportional_lpsi(traj["pose"][k, lead], traj["pose"][k, i], traj["l_d"][k, i],
                                                  traj["psi_d"][k, i], d, **gains[robot])
            np.testing.assert_allclose(traj["command"][k, i, :2], direct, rtol=1e-12, atol=1e-15)
            np.testing.assert_allclose(cmd.values, direct, rtol=1e-12, atol=1e-15)
            assert traj[f"diag/{robot}/l"][k] == pytest.approx(traj["l"][k, i], abs=1e-12)


@pytest.mark.parametrize("plant,tol", [("nominal", 1e-5), ("mujoco", 1e-3)])
def test_the_law_without_feed_forward_lags_a_straight_leader_by_v_over_k(law_module, plant, tol):
    speed, k_l = 0.1, 2.0
    sc = api.parse_scenario(behind_a_line_leader("proportional_lpsi", speed=speed, gains={"k_l": k_l}))
    res = api.run(sc, plant=plant)
    assert res.ok, res.reason
    lag, bearing = res.trajectory["distance_error"][-1, 1], res.trajectory["bearing_error"][-1, 1]
    # l_dot = k_l (l_d - l) - v_L cos(psi) = 0 at psi = pi  =>  l - l_d = v_L / k_l = 50 mm
    assert lag == pytest.approx(speed / k_l, rel=tol)
    assert abs(bearing) < 1e-3
    # and l_psi_fl, which feeds the leader's velocity forward, has no such lag
    ff = api.run(api.parse_scenario(behind_a_line_leader("l_psi_fl", speed=speed)), plant=plant)
    assert abs(ff.trajectory["distance_error"][-1, 1]) < 0.05 * speed / k_l


# -- examples ------------------------------------------------------------------------------------


def test_compare_example_runs_the_law_in_workers_and_matches_a_direct_run(tmp_path, law_module):
    ex = example("compare_custom")
    status, rows = ex.compare_custom(tmp_path / "cmp", duration=0.2, jobs=1)
    assert status == 0
    assert [r["follower_controller"] for r in rows] == list(ex.LAWS)
    assert all(r["status"] == "ok" for r in rows), [r["reason"] for r in rows]
    figures = sorted(p.name for p in (tmp_path / "cmp" / "figures").glob("*.png"))
    assert "seed002_task1_string_circle_errors.png" in figures
    assert "proportional_lpsi" in ex.table(rows)
    # the worker's run is the same run as formation_mj.run in this process: the same floats
    direct = api.run(api.load_scenario(ex.SCENARIO, controllers={"follower": "proportional_lpsi"}), duration=0.2)
    row = rows[0]
    for robot in ("f2", "f3"):
        for key in ("position_error_rms_m", "distance_error_rms_m", "bearing_error_rms_rad"):
            assert float(row[f"{robot}.{key}"]) == direct.metrics["robots"][robot][key]


def test_build_scenario_example_runs_on_both_plants_and_settles_at_alpha(capsys):
    ex = example("build_scenario")
    sc = ex.scenario(4, duration=2.0)
    assert [r.follows for r in sc.robots] == [None, "leader", "leader", "f1", "f2"]
    results = ex.run_both(sc)
    assert set(results) == {"mujoco", "nominal"}
    alpha = sc.controllers["l_psi_fl"]["alpha1"]
    for plant, res in results.items():
        assert res.ok, (plant, res.reason)
        for i, spec in enumerate(sc.robots[1:], start=1):
            e0 = res.trajectory["position_error"][0, i]
            expected = math.log(e0 / 0.005) / alpha  # both l and psi errors decay at alpha1 = alpha2
            settle = res.metrics["robots"][spec.name]["settling_time_s"]
            assert settle == pytest.approx(expected, rel=0.03 if plant == "nominal" else 0.1), (plant, spec.name)
    assert ex.main(["--followers", "2", "--duration", "0.3"]) == 0
    assert "nominal rms mm" in capsys.readouterr().out


def test_preset_and_reference_example_through_the_cli(tmp_path):
    toml = EXAMPLES / "figure8_heavy.toml"
    # without the plugin the file names nothing known: rejected, in a fresh process
    bare = subprocess.run([sys.executable, "-m", "formation_mj.cli", "validate", str(toml)], capture_output=True,
                          text=True, timeout=120)
    assert bare.returncode == 2 and "figure8" not in bare.stdout
    assert "robots[0].preset" in bare.stderr or "reference.type" in bare.stderr, bare.stderr
    assert main(["validate", str(toml), "--plugin", str(PRESET_PLUGIN)]) == 0
    assert main(["run", str(toml), "--plugin", str(PRESET_PLUGIN), "--duration", "1", "--out", str(tmp_path),
                 "--quiet"]) == 0
    from formation_mj.runner import prepare

    params = prepare(api.load_scenario(toml)).params
    assert params[0].mass == pytest.approx(1.0) and params[1].mass == pytest.approx(1.0)
    assert params[2].mass == pytest.approx(0.5)  # f2 keeps the default preset


def test_list_shows_what_plugins_register(capsys):
    assert main(["list", "--plugin", str(LAW_PLUGIN), "--plugin", str(PRESET_PLUGIN)]) == 0
    out = capsys.readouterr().out
    assert "proportional_lpsi" in out and "seed 004 eq. 23-27 input matrix" in out
    assert "heavy" in out and "figure8" in out


# -- plugin mistakes ---------------------------------------------------------------------------------

BAD_LAWS = '''
import numpy as np
from formation_mj.api import Command, Controller, register_controller


class Bad(Controller):
    role = "follower"

    def reset(self, obs):
        self.k = 0

    def step(self, obs):
        self.k += 1
        return self.bad(self.k) if self.k > 2 else Command("velocity", np.zeros(2))


@register_controller("api_test_shape")
class Shape(Bad):
    def bad(self, k):
        return Command("velocity", np.zeros(3))  # (u, w, omega) on a diffdrive robot


@register_controller("api_test_nan")
class NaN(Bad):
    def bad(self, k):
        return Command("velocity", np.array([np.nan, 0.0]))


@register_controller("api_test_raise")
class Raise(Bad):
    def bad(self, k):
        return 1 / 0


@register_controller("api_test_tuple")
class Tuple(Bad):
    def bad(self, k):
        return (0.0, 0.0)
'''
EXPECTED = {"api_test_shape": "returned a velocity command of shape (3,)",
            "api_test_nan": "returned a non-finite command [nan, 0.0]",
            "api_test_raise": "raised ZeroDivisionError", "api_test_tuple": "returned tuple, not a Command"}


def test_bad_laws_are_failed_rows_naming_law_robot_and_step(tmp_path, capsys):
    plugin = tmp_path / "bad_laws.py"
    plugin.write_text(BAD_LAWS)
    out = tmp_path / "cmp"
    status = main(["compare", str(TRIANGLE), "--plugin", str(plugin), "--controllers",
                   f"follower={','.join(EXPECTED)}", "--duration", "0.1", "--jobs", "1", "--out", str(out), "--quiet"])
    assert status == 3  # some runs failed; the batch itself completed
    with (out / "results.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["follower_controller"] for r in rows] == list(EXPECTED)
    for r in rows:
        law = r["follower_controller"]
        assert r["status"] == "failed"
        assert f"controller {law!r} of robot 'f1'" in r["reason"] and "step 2 (t = 0.020 s)" in r["reason"]
        assert EXPECTED[law] in r["reason"], r["reason"]
    # `run` says the same and exits 3
    capsys.readouterr()
    assert main(["run", str(TRIANGLE), "--plugin", str(plugin), "--controller", "follower=api_test_shape",
                 "--duration", "0.1", "--out", str(tmp_path / "run"), "--quiet"]) == 3
    assert EXPECTED["api_test_shape"] in capsys.readouterr().err


@pytest.mark.parametrize("command", ["run", "validate", "list", "compare"])
def test_a_plugin_that_fails_to_import_is_exit_status_2(tmp_path, capsys, command):
    plugin = tmp_path / f"broken_{command}.py"
    plugin.write_text("import numpy\n\nraise RuntimeError('broken on purpose')\n")
    args = {"run": ["run", str(TRIANGLE)], "validate": ["validate", str(TRIANGLE)], "list": ["list"],
            "compare": ["compare", str(TRIANGLE), "--out", str(tmp_path / "cmp"), "--jobs", "1"]}[command]
    assert main([*args, "--plugin", str(plugin)]) == 2
    err = capsys.readouterr().err
    assert f"{plugin}: --plugin: plugin failed to import: RuntimeError: broken on purpose (line 3)" in err
    assert "Traceback" not in err
    assert not (tmp_path / "cmp").exists()  # nothing ran


def test_plugin_files_with_the_same_name_are_different_plugins(tmp_path):
    mods = []
    for folder, value in (("a", 1), ("b", 2)):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / "same.py").write_text(f"VALUE = {value}\n")
        mods += api.load_plugins([tmp_path / folder / "same.py"])
    assert [m.VALUE for m in mods] == [1, 2]
    assert api.load_plugins([tmp_path / "a" / "same.py"])[0] is mods[0]  # loaded once
    with pytest.raises(api.ScenarioError, match=r"expected an existing \.py file"):
        api.load_plugins([tmp_path / "a" / "missing.py"])
    (tmp_path / "syntax.py").write_text("def broken(:\n")
    with pytest.raises(api.ScenarioError, match="plugin failed to import: SyntaxError"):
        api.load_plugins([tmp_path / "syntax.py"])


# -- entry points --------------------------------------------------------------------------------


def copy_of(reg: Registry) -> Registry:
    """A registry with the same entries, for a test to add to and then drop."""
    out = Registry(reg.kind)
    for name, entry in reg.items():
        out.add(name, entry)
    return out


@pytest.fixture
def clean_registry(monkeypatch):
    monkeypatch.setattr(controllers, "CONTROLLERS", copy_of(controllers.CONTROLLERS))
    plugins.load_entry_points.cache_clear()  # the entry points of this test's fake distributions
    yield
    plugins.load_entry_points.cache_clear()


def fake_distribution(root: Path, package: str, entry_points: str, files: dict[str, str]) -> None:
    """An installed distribution as importlib.metadata finds it: a package and a dist-info folder."""
    (root / package).mkdir()
    for name, text in {"__init__.py": "", **files}.items():
        (root / package / name).write_text(textwrap.dedent(text))
    info = root / f"{package}-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {package}\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(textwrap.dedent(entry_points))


def test_entry_points_register_modules_and_classes(tmp_path, monkeypatch, clean_registry):
    law = '''
        import numpy as np
        from formation_mj.api import Command, Controller, register_controller

        @register_controller("api_test_ep_module")
        class EpModuleLaw(Controller):
            role = "follower"

            def step(self, obs):
                return Command("velocity", np.zeros(2))
    '''
    files = {"laws.py": law, "other.py": law.replace("EpModuleLaw", "EpClassLaw").replace(
        '@register_controller("api_test_ep_module")', "")}
    fake_distribution(tmp_path, "fmj_api_test_ep", f"""
        [{plugins.ENTRY_POINT_GROUP}]
        ep_module = fmj_api_test_ep.laws
        api_test_ep_class = fmj_api_test_ep.other:EpClassLaw
    """, files)
    monkeypatch.syspath_prepend(str(tmp_path))
    api.load_entry_points()
    assert controllers.CONTROLLERS["api_test_ep_module"].__module__ == "fmj_api_test_ep.laws"
    cls = controllers.CONTROLLERS["api_test_ep_class"]
    assert cls.__name__ == "EpClassLaw" and cls.name == "api_test_ep_class"
    api.load_entry_points()  # once per process: a second call changes nothing


def test_a_broken_entry_point_is_bad_input_every_time(tmp_path, monkeypatch, clean_registry):
    fake_distribution(tmp_path, "fmj_api_test_broken", f"""
        [{plugins.ENTRY_POINT_GROUP}]
        broken = fmj_api_test_broken.laws
        not_a_law = fmj_api_test_broken.other:VALUE
    """, {"laws.py": "raise ImportError('missing dependency')\n", "other.py": "VALUE = 3\n"})
    monkeypatch.syspath_prepend(str(tmp_path))
    for _ in range(2):
        with pytest.raises(api.ScenarioError, match=r"entry point broken = 'fmj_api_test_broken.laws' of "
                                                    r"fmj_api_test_broken failed to import: ImportError: missing"):
            api.load_entry_points()
    (tmp_path / "fmj_api_test_broken" / "laws.py").write_text("")
    monkeypatch.delitem(sys.modules, "fmj_api_test_broken.laws", raising=False)
    with pytest.raises(api.ScenarioError, match=r"not_a_law.*expected a module or a Controller subclass, got int"):
        api.load_entry_points()


# -- presets and references ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def preset_plugin():
    """The preset and reference example, loaded the way `--plugin` loads it (once per process)."""
    return api.load_plugins([PRESET_PLUGIN])[0]


@pytest.fixture
def registrations(preset_plugin, monkeypatch):
    """Forget the presets and reference types a test registers (the example plugin's stay)."""
    presets = {name: set(rt.presets) for name, rt in api.ROBOT_TYPES.items()}
    monkeypatch.setattr(profiles, "REFERENCE_TYPES", copy_of(profiles.REFERENCE_TYPES))
    yield
    for name, before in presets.items():
        current = api.ROBOT_TYPES[name].presets
        for key in set(current) - before:
            del current._entries[key]  # a registry forgets nothing on purpose; only the tests do


def one_robot(preset: str = "default", reference: dict | None = None) -> dict:
    return {"duration_s": 1.0, "reference": reference or {"type": "line", "speed": 0.1},
            "robots": [{"name": "leader", "type": "diffdrive", "preset": preset, "pose": [0.0, 0.0, 0.0],
                        "controller": "kanayama"}]}


def test_register_preset_changes_the_compiled_robot(registrations):
    from formation_mj.runner import prepare

    motor = {"k": 0.01, "resistance": 2.0, "gear": 30.0, "v_max": 6.0, "i_max": 1.0, "rotor_inertia": 2e-7}
    api.register_preset("diffdrive", "api_test_big", "test: heavier, longer look-ahead, other motor",
                        {"mass": 0.8, "lookahead": 0.08, "motor": motor})
    big, default = (prepare(api.parse_scenario(one_robot(p))).params[0] for p in ("api_test_big", "default"))
    # read back from the compiled model, not copied from the overrides: `mass` is the robot's total
    # (the chassis takes what the two 0.02 kg wheels leave, assets/mjcf/diffdrive/README.md)
    assert big.mass == pytest.approx(0.8, rel=1e-9) and default.mass == pytest.approx(0.5, rel=1e-9)
    assert big.lookahead == pytest.approx(0.08) and default.lookahead == pytest.approx(0.05)
    assert big.motor.gear == pytest.approx(30.0) and big.motor.torque_limit == pytest.approx(30 * 0.01 * 1.0)
    assert big.wheel_radius == pytest.approx(default.wheel_radius)


def test_register_preset_rejects_duplicates_and_mistakes(registrations):
    api.register_preset("diffdrive", "api_test_p", "test", {"mass": 0.7})
    api.register_preset("diffdrive", "api_test_p", "test", {"mass": 0.7})  # the same again: a no-op
    bad = [
        (("diffdrive", "api_test_p", "test", {"mass": 0.9}), "already registered"),
        (("diffdrive", "seed004", "mine", {}), "already registered"),
        (("hovercraft", "x", "test", {}), "unknown robot type 'hovercraft'"),
        (("diffdrive", "not a name", "test", {}), "must be an identifier"),
        (("omni", "api_test_q", "test", {"half_track": 0.1}), r"unknown override\(s\) \['half_track'\]"),
        (("diffdrive", "api_test_q", "test", {"mass": -1.0}), "mass must be a positive number"),
        (("diffdrive", "api_test_q", "test", {"motor": {"k": 0.1}}), "motor must be a table of exactly"),
        (("diffdrive", "api_test_q", "test", {"chassis_inertia": [1e-3, 1e-3]}), "3 principal inertias"),
        (("diffdrive", "api_test_q", "test", {"caster_x": "behind"}), "caster_x must be a finite number"),
    ]
    for args, message in bad:
        with pytest.raises(ValueError, match=message):
            api.register_preset(*args)
    assert "api_test_q" not in api.ROBOT_TYPES["diffdrive"].presets and "api_test_q" not in api.ROBOT_TYPES[
        "omni"].presets


def test_registered_reference_is_its_path_driven_forwards(preset_plugin):
    ref = api.build_reference({"type": "figure8", "a": 0.8, "period": 25.0}, start_pose=(1.0, 2.0, 0.0))
    t = np.linspace(0.0, 25.0, 2001)
    s = ref.sample_many(t)
    h = 1e-6
    ahead = ref.sample_many(t + h)  # forward differences check the analytic derivatives
    np.testing.assert_allclose(s["p"][0], [1.0, 2.0])  # the default centre: the leader's start
    np.testing.assert_allclose(s["p"][-1], [1.0, 2.0], atol=1e-12)  # one period: back at the centre
    np.testing.assert_allclose(s["dp"], (ahead["p"] - s["p"]) / h, atol=1e-5)
    np.testing.assert_allclose(s["v"], np.hypot(s["dp"][:, 0], s["dp"][:, 1]), rtol=1e-12)
    np.testing.assert_allclose(np.cos(s["theta"]) * s["v"], s["dp"][:, 0], atol=1e-12)
    theta_rate = api.wrap(ahead["theta"] - s["theta"]) / h
    np.testing.assert_allclose(s["omega"], theta_rate, atol=1e-4)
    v_rate = (ahead["v"] - s["v"]) / h
    np.testing.assert_allclose(s["dv"], v_rate, atol=1e-5)
    assert s["theta"][0] == pytest.approx(math.pi / 4)  # leaves the centre at 45 degrees


def test_register_reference_rejects_duplicates_and_bad_builders(preset_plugin, registrations):
    builder = preset_plugin.build_figure8
    api.register_reference("figure8", builder, "Gerono lemniscate: a, period, center (example plugin)")  # no-op
    with pytest.raises(ValueError, match="'figure8' is already registered by"):
        api.register_reference("figure8", lambda spec, **kw: None, "another")
    with pytest.raises(ValueError, match="'circle' is already built in"):
        api.register_reference("circle", builder, "mine")
    with pytest.raises(ValueError, match="must be callable"):
        api.register_reference("api_test_nothing", 3, "not a builder")

    def raises(spec, **kw):
        return 1 / 0

    api.register_reference("api_test_raises", raises, "test")
    api.register_reference("api_test_none", lambda spec, **kw: None, "test")
    api.register_reference("api_test_nan", lambda spec, **kw: api.PathReference(
        lambda t: [np.full((t.size, 2), np.nan)] * 4), "test")
    cases = [
        ({"type": "figure8", "a": 0.8, "period": 25.0, "radius": 1.0}, "reference.radius: unknown key"),
        ({"type": "figure8", "a": -0.8, "period": 25.0}, "reference.a: expected a positive number"),
        ({"type": "api_test_raises"}, "reference: reference type 'api_test_raises': the builder raised "
                                      "ZeroDivisionError: division by zero"),
        ({"type": "api_test_none"}, "the builder returned NoneType, not a Reference"),
        ({"type": "api_test_nan"}, "its sample at t = 0 has p = \\[\\[nan, nan\\]\\]"),
        ({"type": "figure9"}, "reference.type: unknown value 'figure9'; expected one of"),
    ]
    for spec, message in cases:
        with pytest.raises(api.ScenarioError, match=message):
            api.parse_scenario(one_robot(reference=spec))
