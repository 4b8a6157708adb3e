"""Malformed scenarios exit with status 2 and one message naming the file and the key, no traceback."""

from pathlib import Path

import pytest

from formation_mj.cli import main

ROOT = Path(__file__).resolve().parents[2]
GOOD = (ROOT / "scenarios" / "triangle_line.toml").read_text()


def _case(tmp_path: Path, content: str | bytes | None, name: str = "bad.toml") -> Path:
    p = tmp_path / name
    if isinstance(content, bytes):
        p.write_bytes(content)
    elif content is not None:
        p.write_text(content)
    return p


CASES = {
    "missing file": (None, "file not found"),
    "empty file": ("", "empty"),
    "non-UTF-8": (b"name = \"\xff\xfe\"\n", "UTF-8"),
    "binary": (b"\x00\x01\x02\x03", "UTF-8|NUL"),
    "TOML syntax": (GOOD.replace("duration_s = 20.0", "duration_s = = 20.0"), "TOML syntax"),
    "unknown key": (GOOD.replace("duration_s = 20.0", "duration_s = 20.0\ndurration = 3"), "durration"),
    "wrong type": (GOOD.replace("duration_s = 20.0", 'duration_s = "long"'), "duration_s"),
    "missing field": (GOOD.replace('type = "diffdrive"\npreset = "seed004"\npose = [0.0, 0.05, 0.0]',
                                   'type = "diffdrive"\npreset = "seed004"'), r"robots\[0\]\.pose"),
    "unknown robot type": (GOOD.replace('type = "diffdrive"', 'type = "hovercraft"', 1), r"robots\[0\]\.type"),
    "unknown preset": (GOOD.replace('preset = "seed004"', 'preset = "seed999"', 1), r"robots\[0\]\.preset"),
    "unknown controller": (GOOD.replace('controller = "kanayama"', 'controller = "magic"'), r"robots\[0\]\.controller"),
    "follower law on leader": (GOOD.replace('controller = "kanayama"', 'controller = "l_psi_fl"'),
                               r"robots\[0\]\.controller"),
    "unknown gain": (GOOD.replace("alpha1 = 2.0", "alpha9 = 2.0"), r"controllers\.l_psi_fl\.alpha9"),
    "zero timestep": (GOOD.replace("timestep_s = 0.001", "timestep_s = 0.0"), "timestep_s"),
    "negative timestep": (GOOD.replace("timestep_s = 0.001", "timestep_s = -0.001"), "timestep_s"),
    "period not a multiple": (GOOD.replace("control_period_s = 0.01", "control_period_s = 0.0105"), "control_period_s"),
    "robots overlap": (GOOD.replace("pose = [-0.22, 0.16, 0.35]", "pose = [0.03, 0.06, 0.35]"), r"robots\[1\]\.pose"),
    "robot in obstacle": (GOOD + '\n[[obstacles]]\nshape = "cylinder"\npos = [0.0, 0.1]\nradius = 0.1\n',
                          r"robots\[0\]\.pose"),
    "unknown follows": (GOOD.replace('follows = "leader"', 'follows = "nobody"', 1), r"robots\[1\]\.follows"),
    "unknown reference type": (GOOD.replace('type = "line"', 'type = "spline"'), r"reference\.type"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_scenario_exits_2_naming_key(case, tmp_path, capsys):
    import re

    content, pattern = CASES[case]
    path = _case(tmp_path, content)
    rc = main(["validate", str(path)])
    err = capsys.readouterr().err
    assert rc == 2
    assert str(path) in err
    assert re.search(pattern, err), err
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_run_with_bad_input_writes_nothing(tmp_path, capsys):
    path = _case(tmp_path, GOOD.replace("timestep_s = 0.001", "timestep_s = 0.0"))
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--quiet"]) == 2
    assert not out.exists()


# -- every user-causable failure: exit 2, one stderr line, no traceback, quickly ------------------

FAULT = '\n[faults]\n[[faults.motor]]\nrobot = "f1"\nwheel = 7\nt_s = 1.0\nkind = "stuck"\n'
MASS = "\n[uncertainty]\nfixed = { mass = 1e6 }\n"
ROBOT = '[[robots]]\nname = "r{i}"\ntype = "diffdrive"\npreset = "seed004"\npose = [{x}, {y}, 0.0]\nfollows = "leader"\n' \
        'l_d = 0.12\npsi_d = 3.1\ncontroller = "l_psi_fl"\n'
MANY = GOOD.replace("half_size_m = [5.0, 5.0]", "half_size_m = [50.0, 50.0]") + "".join(
    ROBOT.format(i=i, x=-40 + 0.3 * (i % 250), y=-40 + 0.3 * (i // 250)) for i in range(2000))

# class -> (file content, pattern the one line must match)
INPUT_CASES = {
    "parser recursion: nested arrays": (GOOD + "deep = " + "[" * 3000 + "]" * 3000 + "\n", "nested"),
    "parser recursion: nested inline tables": ("deep = " + "{a = " * 2000 + "1" + "}" * 2000 + "\n" + GOOD, "nested"),
    "nested deeper than the limit": (GOOD + "deep = " + "[" * 40 + "]" * 40 + "\n", "nested more than"),
    "400-digit integer in a number field": (GOOD.replace("duration_s = 20.0", "duration_s = " + "9" * 400),
                                            "duration_s: .*400 digits"),
    "400-digit integer in an integer field": (GOOD.replace("seed = 0", "seed = " + "9" * 400), "seed: .*400 digits"),
    "5000-digit integer": (GOOD.replace("seed = 0", "seed = " + "9" * 5000), "thousands of digits"),
    "duration_s = 1e12": (GOOD.replace("duration_s = 20.0", "duration_s = 1e12"), "duration_s: .*robot-steps; the limit"),
    "duration_s = 1e308": (GOOD.replace("duration_s = 20.0", "duration_s = 1e308"), "duration_s: .*the limit"),
    "recorded arrays over the limit": (GOOD.replace("duration_s = 20.0", "duration_s = 1e6").replace(
        "timestep_s = 0.001", "timestep_s = 0.01"), "GiB of recorded arrays; the limit is 8 GiB"),
    "fault on a wheel the robot lacks": (GOOD + FAULT, r"faults\.motor\[0\]\.wheel: .*wheels 0\.\.1"),
    "gain given as a string": (GOOD.replace("alpha1 = 2.0", 'alpha1 = "fast"'), r"controllers\.l_psi_fl\.alpha1: l_psi_fl"),
    "negative gain": (GOOD.replace("alpha1 = 2.0", "alpha1 = -2.0"), r"l_psi_fl: -2 is outside .*proof"),
    "radian key in degrees": (GOOD.replace("psi_d_deg = 120.0", "psi_d = 120.0", 1), r"psi_d: .*psi_d_deg"),
    "degree key of a million": (GOOD.replace("pose = [-0.22, 0.16, 0.35]", "pose_deg = [-0.22, 0.16, 1e6]"),
                                r"pose_deg\[2\]: .*turns"),
    "l_d = 1e308": (GOOD.replace("l_d = 0.12", "l_d = 1e308", 1), r"robots\[1\]\.l_d: .*diagonal"),
    "pose beyond the arena": (GOOD.replace("pose = [-0.22, 0.16, 0.35]", "pose = [1e300, 0.16, 0.35]"),
                              r"robots\[1\]\.pose: .*outside the arena"),
    "start speed of 1e6 m/s": (GOOD.replace('controller = "kanayama"', 'controller = "kanayama"\nvelocity = [1e6, 0.0]'),
                               r"robots\[0\]\.velocity: .*no-load speed"),
    "mass factor of 1e6": (GOOD + MASS, r"uncertainty\.fixed\.mass: .*expected 0.25 to 4"),
    "hostile scenario name": (GOOD.replace("seed = 0", 'seed = 0\nname = "../../escaped"'), "name: expected a name"),
    "empty opt-out reason": (GOOD.replace("seed = 0", 'seed = 0\nallow_unstable_gains = ""'), "allow_unstable_gains"),
    "more robots than the limit": (MANY, "2003 robots requested; the limit is 2000"),
    "reference speed of 1e6 m/s": (GOOD.replace("speed = 0.1", "speed = 1e6"),
                                   r"reference\.speed: the reference leaves the arena at t = 0\.01 s"),
    "reference speed of 1e6 m/s in an arena it stays in": (
        GOOD.replace("speed = 0.1", "speed = 1e6").replace("half_size_m = [5.0, 5.0]", "half_size_m = [1e8, 5.0]"),
        r"reference\.speed: the reference's peak speed 1e\+06 m/s is above the no-load speed of robot '(leader|f1|f2)'"),
    "duration not a whole number of control periods": (GOOD.replace("duration_s = 20.0", "duration_s = 20.0049"),
                                                       r"duration_s: 20\.0049 s is not a whole number of control periods"),
    "duration under one control period": (GOOD.replace("duration_s = 20.0", "duration_s = 0.004").replace(
        "metrics_from_s = 10.0", "metrics_from_s = 0.0"), r"duration_s: 0\.004 s is shorter than one control period"),
    "two formation changes for one robot at one time": (
        GOOD + "".join(f'\n[[formation_changes]]\nt_s = {t}\nrobot = "{r}"\nl_d = {l}\npsi_d = 2.0\n'
                       for t, r, l in ((5.0, "f1", 0.2), (1.0, "f2", 0.2), (5.0, "f1", 0.3))),
        r"formation_changes\[2\]: formation_changes\[0\] and formation_changes\[2\] both change robot 'f1' at t = 5 s"),
    "l_d = 0 behind a robot": (GOOD.replace("l_d = 0.12", "l_d = 0.0", 1),
                               r"robots\[1\]\.l_d: l_d = 0 m .*expected a distance > 0"),
    "offset [0, 0] behind a robot": (GOOD.replace("l_d = 0.12\npsi_d_deg = 120.0", "offset = [0.0, 0.0]", 1),
                                     r"robots\[1\]\.offset: l_d = 0 m"),
}


def _one_clean_line(err: str) -> str:
    assert "Traceback" not in err, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("error: "), err
    return lines[0]


@pytest.mark.parametrize("case", sorted(INPUT_CASES))
def test_every_bad_input_class_exits_2_with_one_line(case, tmp_path, capsys):
    import re
    import time

    content, pattern = INPUT_CASES[case]
    path = _case(tmp_path, content)
    start = time.perf_counter()
    rc = main(["validate", str(path)])
    elapsed = time.perf_counter() - start
    line = _one_clean_line(capsys.readouterr().err)
    assert rc == 2
    assert str(path) in line
    assert re.search(pattern, line), line
    assert elapsed < 5.0


def _option_cases(tmp: Path) -> dict[str, list[str]]:
    good, a_file = tmp / "good.toml", tmp / "a_file.txt"
    s = str(good)
    return {
        "--duration inf": ["run", s, "--duration", "inf"],
        "--duration 1e12": ["run", s, "--duration", "1e12", "--out", str(tmp / "o")],
        "--seed -1": ["run", s, "--seed", "-1"],
        "--out an existing file": ["run", s, "--out", str(a_file)],
        "--out under a file": ["run", s, "--out", str(a_file / "sub")],
        "--out unwritable": ["run", s, "--out", "/proc/formation-mj-out"],
        "--rerun unwritable": ["run", s, "--rerun", "/proc/formation-mj.rrd", "--out", str(tmp / "o")],
        "export unwritable": ["export", s, "/proc/formation-mj.xml"],
        "run with a list of laws": ["run", s, "--controller", "follower=l_psi_fl,apf"],
        "compare --jobs 0": ["compare", s, "--jobs", "0"],
        "compare --jobs -1": ["compare", s, "--jobs", "-1"],
        "compare --out an existing file": ["compare", s, "--out", str(a_file)],
        "sweep --duration 1e12": ["sweep", s, "--duration", "1e12", "--out", str(tmp / "sw")],
        "audit --out under a file": ["audit", "--quick", "--out", str(a_file / "sub")],
        "view of a missing file": ["view", str(tmp / "missing.rrd")],
        "--duration of no control step": ["run", s, "--duration", "0.0001", "--out", str(tmp / "o")],
        "--duration not a whole number of periods": ["run", s, "--duration", "2.0049", "--out", str(tmp / "o")],
        "--out= (empty)": ["run", s, "--out="],
        "compare --out= (empty)": ["compare", s, "--out="],
        "audit --out= (empty)": ["audit", "--quick", "--out="],
        "--rerun= (empty)": ["run", s, "--rerun=", "--out", str(tmp / "o")],
        "export to an empty path": ["export", s, ""],
    }


OPTION_CASES = sorted(_option_cases(Path("/nonexistent")))


@pytest.mark.parametrize("case", OPTION_CASES)
def test_every_bad_option_exits_2_with_one_line(case, tmp_path, capsys, monkeypatch):
    import time

    monkeypatch.chdir(tmp_path)
    _case(tmp_path, GOOD, "good.toml")
    _case(tmp_path, "x", "a_file.txt")
    argv = _option_cases(tmp_path)[case]
    start = time.perf_counter()
    rc = main(argv)
    elapsed = time.perf_counter() - start
    _one_clean_line(capsys.readouterr().err)
    assert rc == 2
    assert elapsed < 5.0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file.txt", "good.toml"]  # nothing written


def test_compare_duration_not_a_whole_number_of_periods_exits_2_naming_the_option(tmp_path, capsys):
    """As `run --duration` (in the timed cases above); compare's first call imports matplotlib
    for its figure formats, seconds on a loaded machine, so it is not timed here."""
    path = _case(tmp_path, GOOD, "good.toml")
    assert main(["compare", str(path), "--duration", "2.0049", "--out", str(tmp_path / "c")]) == 2
    line = _one_clean_line(capsys.readouterr().err)
    assert line == (f"error: --duration: 2.0049 s is not a whole number of control periods (0.01 s): expected a "
                    f"multiple such as 2 or 2.01 s (the control period of {path})")
    assert not (tmp_path / "c").exists()


def test_unreachable_dask_scheduler_exits_2_within_10_s(tmp_path):
    import socket
    import subprocess
    import sys
    import time

    pytest.importorskip("dask.distributed")
    with socket.socket() as s:  # a port where nothing listens
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "formation_mj.cli", "sweep", str(ROOT / "scenarios" / "triangle_line.toml"),
                           "--engine", "dask", "--scheduler", f"tcp://127.0.0.1:{port}", "--duration", "0.1",
                           "--out", str(tmp_path / "out"), "--quiet"], capture_output=True, text=True, timeout=60)
    assert time.perf_counter() - start < 10.0
    assert proc.returncode == 2
    assert "no Dask scheduler answered" in _one_clean_line(proc.stderr)


def test_mujoco_warnings_are_silenced_and_fail_the_run(tmp_path, capfd):
    """A plant driven unstable (1e6 m/s forced on after the start checks): MuJoCo's own warning
    lines (dozens, one per step) are not printed; the run fails with the one formation-mj reason."""
    import mujoco

    from formation_mj.runner import run

    before = mujoco.get_mju_user_warning()

    def shove(plant):
        plant.set_velocities([(1e6, 0.0, 0.0)] * 3)

    res = run(_case(tmp_path, GOOD), duration=0.5, on_start=shove)
    out, err = capfd.readouterr()
    assert res.status == "failed"
    assert res.reason.startswith("MuJoCo warning mjWARN_")
    assert "Nan, Inf" not in out + err and "WARNING" not in out + err
    assert mujoco.get_mju_user_warning() is before  # the previous handler is back after the run


def test_unstable_gains_pass_with_the_opt_out_recorded(tmp_path):
    from formation_mj.runner import run
    from formation_mj.scenario.schema import load_scenario

    text = GOOD.replace("alpha1 = 2.0", "alpha1 = -0.5").replace(
        "seed = 0", 'seed = 0\nallow_unstable_gains = "divergence study"')
    sc = load_scenario(_case(tmp_path, text))
    assert sc.allow_unstable_gains == "divergence study"
    res = run(sc, duration=0.05, plant="nominal")
    assert res.metrics["allow_unstable_gains"] == "divergence study"
    # the opt-out covers ranges only: a string is still refused
    with pytest.raises(Exception, match="expected a number"):
        load_scenario(_case(tmp_path, text.replace("alpha1 = -0.5", 'alpha1 = "x"'), "s.toml"))


def test_plausible_values_at_their_bounds_pass(tmp_path):
    """Each bound lets the largest sensible value through."""
    from formation_mj.runner import build_robots, prepare
    from formation_mj.scenario.schema import load_scenario

    text = (GOOD.replace("psi_d_deg = 120.0", "psi_d = 6.28", 1)
            .replace("pose = [-0.22, 0.16, 0.35]", "pose_deg = [-0.22, 0.16, 1440.0]")
            .replace('controller = "kanayama"', 'controller = "kanayama"\nvelocity = [2.0, 0.0]')
            + "\n[uncertainty]\nfixed = { mass = 4.0 }\n"
            + '\n[faults]\n[[faults.motor]]\nrobot = "f1"\nwheel = 1\nt_s = 1.0\nkind = "stuck"\n')
    sc = load_scenario(_case(tmp_path, text))
    build_robots(sc, prepare(sc).params)


def test_robot_count_limit_is_checked_before_parsing_robots(tmp_path, capsys):
    import time

    path = _case(tmp_path, MANY)
    start = time.perf_counter()
    assert main(["validate", str(path)]) == 2
    assert time.perf_counter() - start < 5.0
    assert "the limit is 2000" in _one_clean_line(capsys.readouterr().err)


PERIOD_LAW = '''
from formation_mj.api import Controller, register_controller


@register_controller("bad_input_needs_1khz")
class NeedsOneKilohertz(Controller):
    role = "follower"
    control_period_range_s = (1e-3, 1e-3)
'''


def test_law_that_needs_another_control_period_exits_2_with_one_line(tmp_path, capsys):
    """A law that declares its control periods is refused at any other scenario period, naming
    the robot, the law, what it needs and the scenario's period."""
    plugin = _case(tmp_path, PERIOD_LAW, "needs_1khz.py")
    path = _case(tmp_path, GOOD.replace('controller = "l_psi_fl"', 'controller = "bad_input_needs_1khz"', 1))
    assert main(["validate", str(path), "--plugin", str(plugin)]) == 2
    line = _one_clean_line(capsys.readouterr().err)
    assert str(path) in line
    assert "robots[1].controller: robot 'f1': law 'bad_input_needs_1khz' needs a control period of 0.001 s, not 0.01 s" \
        in line, line
    ok = _case(tmp_path, path.read_text().replace("control_period_s = 0.01", "control_period_s = 0.001"), "ok.toml")
    assert main(["validate", str(ok), "--plugin", str(plugin)]) == 0
