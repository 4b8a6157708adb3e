"""A sweep that varies an option the run's plant cannot express reports those variants `not
applicable` and runs the others; the same option fixed in the scenario is bad input (exit 2)."""

import csv
from pathlib import Path

from formation_mj.cli import main

SCENARIO = str(Path(__file__).resolve().parents[2] / "scenarios" / "triangle_line.toml")


def test_a_swept_friction_error_is_not_applicable_on_the_nominal_plant(tmp_path, capsys):
    out = tmp_path / "out"
    args = ["sweep", SCENARIO, "--param", "uncertainty.friction=0.0,0.1", "--plant", "nominal", "--duration", "0.05",
            "--jobs", "1", "--quiet", "--out", str(out)]
    assert main(args) == 0
    err = capsys.readouterr().err
    assert "uncertainty.friction=0.1: not applicable on the nominal plant (uncertainty.friction: no tyres" in err
    with (out / "results.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 1  # the 0.0 variant ran; 0.1 did not


def test_a_sweep_whose_every_variant_is_not_applicable_exits_2(tmp_path, capsys):
    args = ["sweep", SCENARIO, "--param", "uncertainty.motor_k=0.1,0.2", "--plant", "nominal", "--duration", "0.05",
            "--jobs", "1", "--quiet", "--out", str(tmp_path / "out")]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no variant can run" in err[0] and "uncertainty.motor_k" in err[0]
    assert not (tmp_path / "out").exists()


def test_an_unswept_option_the_plant_lacks_exits_2_before_anything_runs(tmp_path, capsys):
    text = Path(SCENARIO).read_text() + "\n[disturbances.wheels]\nfrictionloss = 0.001\n"
    path = tmp_path / "s.toml"
    path.write_text(text)
    args = ["compare", str(path), "--plant", "nominal", "--duration", "0.05", "--jobs", "1", "--quiet",
            "--out", str(tmp_path / "out")]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{path}: disturbances.wheels: the nominal plant cannot apply this option" in err[0]
    assert not (tmp_path / "out").exists()
