"""`--safety-filter` on run, compare and sweep, and the `[safety] filter` table in the effective
scenario: a filtered run is its own result (folder, run id), its contacts are never excused,
bad values are one line with exit status 2."""

from __future__ import annotations

import json

import pytest
import tomli_w

from formation_mj.cli import main
from formation_mj.exit_codes import EXIT_BAD_INPUT, EXIT_COLLISION
from tests.cbf.test_filter import head_on

LEADERS = {"reference": {"type": "line", "speed": 0.3}}


def _file(tmp_path, limits_a: dict | None = None, **extra) -> str:
    """Two kanayama leaders on lines through each other (they touch at about 1.8 s unfiltered)."""
    data = head_on("velocity", filtered=False)
    if limits_a:
        data["robots"][0]["limits"] = limits_a
    data.update({"duration_s": 3.0, **LEADERS, **extra})
    a, b = data["robots"]
    for r in (a, b):
        r["controller"] = "kanayama"
        del r["gains"]
    b["reference"] = {"type": "line", "start": b["pose"][:2], "heading": b["pose"][2], "speed": 0.3}
    path = tmp_path / "head_on.toml"
    path.write_text(tomli_w.dumps(data))
    return str(path)


def test_run_with_the_filter_writes_its_own_folder_and_never_excuses_a_contact(tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    path = _file(tmp_path, safety={"expected_contact": "the pair is driven into each other"})
    assert main(["run", path, "--quiet", "--fail-on-collision"]) == 0  # touches, and the file expects it
    assert main(["run", path, "--quiet", "--safety-filter", "cbf", "--fail-on-collision"]) == 0
    filtered = json.loads((tmp_path / "runs" / "head_on_filter_cbf" / "metrics.json").read_text())
    assert not filtered["collision"] and filtered["expected_contact"] is None
    assert filtered["safety_filter"]["settings"]["margin_m"] == 0.01
    assert "[safety.filter]" in (tmp_path / "runs" / "head_on_filter_cbf" / "scenario.toml").read_text()
    # a filtered run that touches exits 4 although the file expects contact: a margin it cannot keep
    # (only a is filtered, and it can only crawl away: b rams it)
    tight = _file(tmp_path, {"v_max": 0.01, "omega_max": 0.1}, duration_s=4.5, safety={
        "expected_contact": "driven into each other", "filter": {"margin_m": 0.0, "walls": False, "robots": ["a"]}})
    assert main(["run", tight, "--quiet", "--fail-on-collision", "--out", str(tmp_path / "t")]) == EXIT_COLLISION
    capsys.readouterr()


@pytest.mark.parametrize(("argv", "message"), [
    (["--safety-filter", "cbf,cbf"], "--safety-filter: 'cbf,cbf' names a value twice"),
    (["--safety-filter", "apf"], "--safety-filter: unknown value 'apf'"),
])
def test_bad_safety_filter_variants_are_one_line_exit_2(tmp_path, capsys, argv, message) -> None:
    assert main(["compare", _file(tmp_path), "--quiet", "--out", str(tmp_path / "c"), *argv]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and message in err, err


def test_compare_runs_the_filter_on_and_off_as_variants(tmp_path, capsys) -> None:
    out = tmp_path / "c"
    assert main(["compare", _file(tmp_path), "--quiet", "--jobs", "1", "--duration", "2.5", "--out", str(out),
                 "--safety-filter", "cbf,none"]) == 0
    rows = [json.loads(p.read_text()) for p in sorted(out.glob("runs/*/metrics.json"))]
    assert len(rows) == 2
    assert sorted(bool(r["collision"]) for r in rows) == [False, True]
    assert sum("safety_filter" in r for r in rows) == 1
    assert "safety_filter.steps_changed" in (out / "results.csv").read_text()
    capsys.readouterr()
