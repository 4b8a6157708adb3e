"""The command line: help for every option, exit codes in --help, --version, one --controller option."""

from __future__ import annotations


def test_every_option_and_positional_has_help_and_the_epilog_lists_exit_codes(capsys):
    import argparse

    from formation_mj.cli import build_parser, main

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for name, p in sub.choices.items():
        for action in p._actions:
            if not isinstance(action, argparse._HelpAction):
                assert action.help, f"{name} {action.dest} has no help"
        assert "exit status" in (p.epilog or "") and "--fail-on-collision" in p.epilog
    assert main(["--help"]) == 0
    text = capsys.readouterr().out
    for code in ("0    ok", "1    audit", "2    bad input", "3    a run failed", "4    the run(s) completed"):
        assert code in text
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.startswith("formation-mj ")
    plugin_help = next(a.help for a in sub.choices["run"]._actions if a.dest == "plugin")
    assert "RUNS AS PYTHON" in plugin_help


def test_controller_option_is_one_in_every_command():
    from formation_mj.cli import build_parser

    parser = build_parser()
    for cmd in ("run", "validate", "compare", "sweep"):
        args = parser.parse_args([cmd, "s.toml", "--controller", "follower=apf"])
        assert args.controller == ["follower=apf"]
    for cmd in ("compare", "sweep"):  # the old spelling stays an alias
        assert parser.parse_args([cmd, "s.toml", "--controllers", "follower=a,b"]).controller == ["follower=a,b"]


SHADOW = '''
from formation_mj.api import Controller, register_controller


@register_controller()
class Shadow(Controller):
    name = "l_psi_fl"
    role = "follower"
'''


def test_a_plugin_law_named_like_a_built_in_is_one_line_exit_2_before_any_output(tmp_path):
    """In a fresh process the built-in laws registered lazily, after the plugin took the name: a
    traceback from the registry, exit 1, and `list` had printed half its table first."""
    import subprocess
    import sys

    plugin = tmp_path / "shadow.py"
    plugin.write_text(SHADOW)
    scenario = str(__import__("pathlib").Path(__file__).resolve().parents[2] / "scenarios" / "triangle_line.toml")
    for argv in (["list"], ["validate", scenario]):
        proc = subprocess.run([sys.executable, "-m", "formation_mj.cli", *argv, "--plugin", str(plugin)],
                              capture_output=True, text=True, timeout=120)
        assert proc.returncode == 2, proc.stderr
        assert proc.stdout == ""
        line = proc.stderr.strip()
        assert "\n" not in line and "Traceback" not in line, proc.stderr
        assert line.startswith(f"error: {plugin}: --plugin: plugin failed to import: ValueError: controller "
                               f"'l_psi_fl' is already registered"), line


def test_python_dash_m_formation_mj_is_the_cli():
    import subprocess
    import sys

    from formation_mj import __version__

    proc = subprocess.run([sys.executable, "-m", "formation_mj", "--version"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == f"formation-mj {__version__}"
    proc = subprocess.run([sys.executable, "-m", "formation_mj", "run", "--out="], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 2


def test_a_mujoco_gl_that_cannot_render_exits_2_before_the_run(tmp_path):
    """MUJOCO_GL set by the user was kept untried: the whole simulation ran, then a traceback, exit 1."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    from formation_mj.record.video import probe_backend

    scenario = str(Path(__file__).resolve().parents[2] / "scenarios" / "triangle_line.toml")
    names = ["not-a-backend"] + (["osmesa"] if probe_backend("osmesa") is not None else [])
    for name in names:
        out = tmp_path / name
        proc = subprocess.run([sys.executable, "-m", "formation_mj", "run", scenario, "--duration", "5", "--video",
                               str(tmp_path / "v.mp4"), "--out", str(out), "--quiet"], capture_output=True, text=True,
                              timeout=120, env={**os.environ, "MUJOCO_GL": name})
        assert proc.returncode == 2, proc.stderr
        line = proc.stderr.strip()
        assert "\n" not in line and line.startswith(f"error: --video: MUJOCO_GL={name} cannot create"), line
        assert not out.exists() and not (tmp_path / "v.mp4").exists()  # nothing ran
