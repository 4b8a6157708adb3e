"""Writes only where told: hostile names through run, compare, sweep and audit leave nothing
outside the output folder; a file stem is sanitised, not rejected; the one join refuses escapes."""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import pytest

from formation_mj.cli import main
from formation_mj.paths import check_name, safe_join, sanitise_name
from formation_mj.scenario.errors import ScenarioError

ROOT = Path(__file__).resolve().parents[1]
GOOD = (ROOT / "scenarios" / "triangle_line.toml").read_text()

HOSTILE = {
    "dot-dot": "..",
    "parent path": "../../escaped",
    "absolute": "/tmp/formation-mj-escaped",
    "separator": "a/b",
    "backslash": "a\\\\b",
    "NUL": "a\\u0000b",
    "very long": "x" * 300,
}


def _tree(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


def _commands(scenario: Path, out: Path, claims: Path) -> dict[str, list[str]]:
    return {
        "run": ["run", str(scenario), "--duration", "0.05", "--quiet"],  # no --out: runs/<name> under the cwd
        "compare": ["compare", str(scenario), "--duration", "0.05", "--out", str(out), "--jobs", "1", "--quiet"],
        "sweep": ["sweep", str(scenario), "--duration", "0.05", "--out", str(out), "--jobs", "1", "--quiet"],
        "audit": ["audit", "--quick", "--claims", str(claims), "--out", str(out)],
    }


@pytest.mark.parametrize("command", ["run", "compare", "sweep", "audit"])
@pytest.mark.parametrize("kind", sorted(HOSTILE))
def test_hostile_names_write_nothing_outside(tmp_path, monkeypatch, capsys, command, kind):
    base = tmp_path / "base"  # everything the command could reach by '..' lies under tmp_path
    work = base / "a" / "b" / "cwd"
    work.mkdir(parents=True)
    monkeypatch.chdir(work)
    text = GOOD.replace("seed = 0", f'seed = 0\nname = "{HOSTILE[kind]}"')
    scenario = work / "hostile.toml"
    scenario.write_text(text)
    claims = work / "claims.toml"
    claims.write_text(f'[[claims]]\nid = "c1"\ntext = "x"\nscenario = "{scenario}"\nmeasure = "rms_position_error_after"\n'
                      f'robot = "f1"\nargs = {{ start = 0.0 }}\ntest = "below"\nthreshold = 1.0\n')
    before = _tree(tmp_path)
    out = work / "out"
    rc = main(_commands(scenario, out, claims)[command])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert "name" in err
    assert _tree(tmp_path) == before  # nothing written anywhere: not outside, not inside either
    assert not Path("/tmp/formation-mj-escaped").exists()


def test_a_stem_is_sanitised_and_the_run_lands_under_runs(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    scenario = tmp_path / "my run (2).toml"
    scenario.write_text(GOOD)
    assert main(["run", str(scenario), "--duration", "0.05", "--quiet"]) == 0
    written = tmp_path / "runs" / sanitise_name("my run (2)")
    assert written.name.startswith("my_run__2_-")
    assert (written / "metrics.json").is_file() and (written / "trajectory.npz").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["my run (2).toml", "runs"]


def test_compare_with_a_sanitised_stem_keeps_every_file_inside_out(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    scenario = tmp_path / "9 lives..toml"
    scenario.write_text(GOOD)
    out = tmp_path / "out"
    assert main(["compare", str(scenario), "--duration", "0.05", "--out", str(out), "--jobs", "1", "--quiet"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["9 lives..toml", "out"]
    figures = list((out / "figures").glob("*.png"))
    assert figures and all(f.name.startswith("s_9_lives_") for f in figures)
    for p in out.rglob("*"):
        assert out.resolve() in p.resolve().parents


def test_name_rule_and_sanitiser():
    assert check_name("f1-a_b", "name") == "f1-a_b"
    for bad in HOSTILE.values():
        with pytest.raises(ScenarioError):
            check_name(bad.encode().decode("unicode_escape"), "name")
    assert sanitise_name("f1-a_b") == "f1-a_b"  # a valid name stays itself
    assert re.fullmatch(r"my_run__2_-[0-9a-f]{8}", sanitise_name("my run (2)"))
    assert re.fullmatch(r"s___-[0-9a-f]{8}", sanitise_name(".."))
    assert len(sanitise_name("x" * 300)) == 64 and sanitise_name("x" * 300) != sanitise_name("x" * 301)
    assert check_name(sanitise_name("../../a b"), "name")
    # stems that read the same once replaced stay apart (they gave one folder, s__, before)
    stems = ["λ", ".", "_", "é", "s__", "s_", "s___"]
    assert len({sanitise_name(s) for s in stems}) == len(stems)
    for s in stems:
        check_name(sanitise_name(s), "name")


def test_two_stems_that_replace_alike_run_into_two_folders(tmp_path, monkeypatch, capsys):
    """`λ.toml` and `..toml` were both runs/s__/: the second run overwrote the first silently."""
    monkeypatch.chdir(tmp_path)
    for stem in ("λ", "."):
        (tmp_path / f"{stem}.toml").write_text(GOOD.replace("seed = 0", f"seed = {len(stem.encode())}"))
        assert main(["run", str(tmp_path / f"{stem}.toml"), "--duration", "0.05", "--quiet"]) == 0
    folders = sorted((tmp_path / "runs").iterdir())
    assert len(folders) == 2
    seeds = sorted(json.loads((f / "metrics.json").read_text())["seed"] for f in folders)
    assert seeds == [1, 2]


def test_safe_join_refuses_escapes(tmp_path):
    assert safe_join(tmp_path, "runs", "a") == tmp_path / "runs" / "a"
    for parts in (("..", "x"), ("/etc",), ("a", "../../x"), ("a\x00b",)):
        with pytest.raises(ScenarioError):
            safe_join(tmp_path, *parts)
    (tmp_path / "link").symlink_to(tmp_path.parent)
    with pytest.raises(ScenarioError, match="outside"):
        safe_join(tmp_path, "link", "x")


def test_output_folder_checks(tmp_path):
    from formation_mj.paths import check_output_dir, check_output_file

    a_file = tmp_path / "f"
    a_file.write_text("x")
    assert check_output_dir(tmp_path / "new" / "deeper", "--out") == tmp_path / "new" / "deeper"
    assert check_output_file(tmp_path / "new" / "rec.rrd", "--rerun")
    for bad in (a_file, a_file / "sub", Path("/proc/formation-mj-x")):
        with pytest.raises(ScenarioError):
            check_output_dir(bad, "--out")
    with pytest.raises(ScenarioError):
        check_output_file(tmp_path, "--rerun")
    assert sorted(os.listdir(tmp_path)) == ["f"]  # the probe left nothing behind
