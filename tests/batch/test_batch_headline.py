"""results.md opens with a headline table (mean, sd, 95 % t interval over seeds, collision share);
compare warns, and results.md says so, when a scenario's seeds cannot change anything."""

import math
from pathlib import Path

import pytest

from formation_mj.batch.report import VariantRuns, headline_markdown, results_markdown
from formation_mj.cli import main
from formation_mj.scenario.schema import load_scenario, parse_scenario
from formation_mj.stats import t_interval

ROOT = Path(__file__).resolve().parents[2]
TRIANGLE = ROOT / "scenarios" / "triangle_line.toml"


def _rows(errors, collisions=None):
    rows = []
    for i, e in enumerate(errors):
        r = {"run_id": f"r{i}", "status": "ok", "f1.position_error_rms_m": e, "f2.position_error_rms_m": e / 2,
             "leader.tracking_error_rms_m": 0.01, "f1.motor_saturation_fraction": 0.1 * i}
        if collisions is not None:
            r["collision"] = collisions[i]
        rows.append(r)
    return rows


def _cells(md: str, quantity: str) -> list[str]:
    line = next(x for x in md.splitlines() if f"| {quantity} |" in x)
    return [c.strip() for c in line.strip("|").split("|")]


def test_headline_reports_the_worst_robot_mean_sd_and_t_interval():
    errors = [0.01, 0.02, 0.03, 0.05]
    g = VariantRuns("a.toml", "a", "x / y", [None] * 4, _rows(errors, [False, True, False, False]))
    md = "\n".join(headline_markdown([g]))
    cells = _cells(md, "worst follower position error RMS [m]")
    mean, sd, lo, hi = t_interval(errors)  # f1 is the worst follower in every run
    assert cells[3:] == ["4", f"{mean:.4g}", f"{sd:.3g}", f"[{lo:.4g}, {hi:.4g}]"]
    assert lo < mean < hi and hi - lo > 2 * sd  # t(0.975, 3) = 3.18 > 2
    assert _cells(md, "runs with collision")[3:5] == ["4", "25% (1/4)"]


def test_headline_gives_no_interval_below_three_seeds_and_missing_collision_is_no_contact():
    g = VariantRuns("a.toml", "a", "x / y", [None] * 2, _rows([0.01, 0.02]))
    md = "\n".join(headline_markdown([g]))
    assert "fewer than 3 seeds" in _cells(md, "worst follower position error RMS [m]")[6]
    assert _cells(md, "runs with collision")[4] == "0% (0/2)"


def test_results_md_opens_with_the_headline_and_flags_seedless_scenarios():
    g = VariantRuns("a.toml", "a", "x / y", [None] * 3, _rows([0.01, 0.02, 0.03]))
    md = results_markdown([g], "t", seedless=["a.toml"])
    assert md.index("## Headline") < md.index("## All metrics")
    assert "cannot change anything" in md
    assert "cannot change anything" not in results_markdown([g], "t")


def test_random_elements_decide_whether_seeds_matter():
    import tomllib

    base = tomllib.loads(TRIANGLE.read_text())
    sc = load_scenario(TRIANGLE)
    assert sc.options.random_elements("mujoco") == []
    for table, plant, expected in [
        ({"start_jitter": {"position_m": 0.01}}, "nominal", ["start jitter"]),
        ({"start_jitter": {"position_m": 0.0}}, "nominal", []),
        ({"sensors": {"position_bias_m": [0.01, 0.0]}}, "mujoco", []),  # a bias is the same every seed
        ({"sensors": {"heading_noise_rad": 0.01}}, "nominal", ["sensor noise"]),
        ({"uncertainty": {"mass": 0.1}}, "mujoco", ["uncertainty"]),
        ({"uncertainty": {"mass": 0.1}}, "nominal", ["uncertainty"]),  # the nominal plant draws it too
        ({"uncertainty": {"friction": 0.1}}, "nominal", []),  # the nominal plant refuses it (no tyres)
        ({"communication": {"packet_loss": 0.1}}, "nominal", ["radio jitter or loss"]),
        ({"communication": {"delay_s": 0.1}}, "nominal", []),
    ]:
        s = parse_scenario({**base, **table})
        assert s.options.random_elements(plant) == expected, table


@pytest.mark.parametrize("jitter", [False, pytest.param(True, marks=pytest.mark.slow)])
def test_compare_warns_when_the_seeds_cannot_change_anything(tmp_path, capsys, jitter):
    src = TRIANGLE.read_text() + ("\n[start_jitter]\nposition_m = 0.005\nrobots = \"followers\"\n" if jitter else "")
    scenario = tmp_path / "tri.toml"
    scenario.write_text(src)
    out = tmp_path / "out"
    status = main(["compare", str(scenario), "--seeds", "3", "--duration", "0.2", "--plant", "nominal",
                   "--out", str(out)])
    assert status == 0
    err = capsys.readouterr().err
    md = (out / "results.md").read_text()
    assert ("cannot change anything" in err) is not jitter
    assert ("cannot change anything" in md) is not jitter
    cells = _cells(md, "worst follower position error RMS [m]")
    sd = float(cells[5])
    assert (sd > 0) is jitter and (sd == 0) is not jitter and math.isfinite(float(cells[4]))
