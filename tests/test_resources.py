"""Shipped files (robots, scenarios, claims) resolve through formation_mj.resources, the wheel's
package configuration names every package and robot folder, and a shipped scenario runs by name."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib

import formation_mj
from formation_mj.cli import build_parser, main
from formation_mj.resources import claims_file, mjcf_dir, scenario_dir, scenario_path, shipped_scenarios
from formation_mj.robots.types import ROBOT_TYPES

ROOT = Path(__file__).resolve().parents[1]


def test_robot_files_resolve_and_exist():
    for _, rtype in ROBOT_TYPES.items():
        for fidelity, file in rtype.files.items():
            assert file.is_file(), (rtype.name, fidelity, file)
            assert file.resolve().is_relative_to(mjcf_dir().resolve())


def test_scenarios_and_claims_resolve_and_exist():
    names = [p.name for p in shipped_scenarios()]
    assert "triangle_line.toml" in names
    assert "claims.toml" not in names  # the audit's claims, not a scenario
    assert claims_file().is_file() and claims_file().parent == scenario_dir()
    for p in shipped_scenarios():
        assert tomllib.loads(p.read_text())  # each is a TOML file


def _wheel_config() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]


def _packages_in(root: Path) -> set[str]:
    """What the wheel must carry: every code package, every robot folder, the scenarios."""
    code = {".".join(p.parent.relative_to(root).parts) for p in (root / "formation_mj").rglob("__init__.py")}
    robots = {f"formation_mj._data.mjcf.{d.name}" for d in (root / "assets" / "mjcf").iterdir() if d.is_dir()}
    return code | robots | {"formation_mj._data.scenarios"}


def test_the_wheel_configuration_names_every_package_and_robot_folder():
    cfg = _wheel_config()
    assert set(cfg["packages"]) == _packages_in(ROOT)
    assert cfg["package-dir"] == {"formation_mj._data.mjcf": "assets/mjcf", "formation_mj._data.scenarios": "scenarios"}
    for pkg in cfg["packages"]:
        if pkg.startswith("formation_mj._data."):
            assert cfg["package-data"][pkg], pkg  # data folders ship their files


def test_an_unlisted_package_or_robot_is_noticed(tmp_path):
    """The comparison above fails for a package or robot folder added without its pyproject line."""
    for folder in ("formation_mj/newpart", "assets/mjcf/diffdrive", "assets/mjcf/hexapod"):
        (tmp_path / folder).mkdir(parents=True)
    (tmp_path / "formation_mj" / "__init__.py").write_text("")
    (tmp_path / "formation_mj" / "newpart" / "__init__.py").write_text("")
    missing = _packages_in(tmp_path) - set(_wheel_config()["packages"])
    assert missing == {"formation_mj.newpart", "formation_mj._data.mjcf.hexapod"}


def test_a_shipped_name_resolves_and_a_local_file_wins(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert scenario_path("triangle_line") == scenario_dir() / "triangle_line.toml"
    assert scenario_path("claims") == Path("claims")  # not a scenario
    assert scenario_path("no_such_scenario") == Path("no_such_scenario")
    assert scenario_path("triangle_line.toml") == Path("triangle_line.toml")  # a suffix means a path
    assert scenario_path("sub/triangle_line") == Path("sub/triangle_line")  # so does a folder
    (tmp_path / "triangle_line").write_text("")
    assert scenario_path("triangle_line") == Path("triangle_line")


def test_run_by_name_from_any_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "triangle_line", "--duration", "0.2", "--quiet", "--out", "o"]) == 0
    metrics = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert metrics["status"] == "ok" and metrics["scenario"] == "triangle_line"
    assert metrics["sim_time_s"] == pytest.approx(0.2)
    assert metrics["provenance"]["scenario_sha256"]  # the shipped file was read
    assert main(["validate", "triangle_line", "seed000_sine"]) == 0
    assert main(["run", "no_such_scenario", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["error: no_such_scenario: file not found"]


def test_list_names_every_shipped_scenario(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for p in shipped_scenarios():
        assert f"  {p.stem}\n" in out
    assert "claims" not in out.split("Robot types")[0]


def test_audit_reads_the_shipped_claims_by_default():
    assert build_parser().parse_args(["audit"]).claims == str(claims_file())


def test_version(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"formation-mj {formation_mj.__version__}"
