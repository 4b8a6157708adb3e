"""`run --rerun` writes a recording readable with rerun's own API; `--viewer` says it needs a display."""

from pathlib import Path

import numpy as np
import pytest

from formation_mj.cli import main

SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "triangle_line.toml"


def test_run_with_rerun_writes_a_recording_of_the_run(tmp_path):
    from rerun.chunk import RrdReader

    rrd = tmp_path / "run.rrd"
    assert main(["run", str(SCENARIO), "--duration", "1", "--out", str(tmp_path / "out"), "--rerun", str(rrd),
                 "--quiet"]) == 0
    store = RrdReader(str(rrd)).stream().collect()
    paths = {str(p) for p in store.schema().entity_paths()}
    for name in ("leader", "f1", "f2"):
        assert f"/world/robots/{name}" in paths
    assert "/plots/f1/distance_error" in paths and "/meta/scenario" in paths
    n = len(np.load(tmp_path / "out" / "trajectory.npz")["t"])
    assert n == 101


def test_viewer_without_display_exits_2_with_a_message(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    if __import__("sys").platform in ("darwin", "win32"):
        pytest.skip("these platforms always have a display")
    assert main(["run", str(SCENARIO), "--viewer", "--duration", "1"]) == 2
    assert "needs a display" in capsys.readouterr().err
