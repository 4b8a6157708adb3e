"""The claims file is well formed: every claim names what exists, says where its threshold and
window come from, runs over at least 10 seeds that really vary, and stores only known verdicts."""

from pathlib import Path

import pytest

from formation_mj.audit import MEASURES, Runner, load_claims, robots_of
from formation_mj.audit.verdicts import BY_CONSTRUCTION, NOT_APPLICABLE, UNDECIDABLE, VERDICTS
from formation_mj.audit.windows import window_gap
from formation_mj.control.controllers import get_controller
from formation_mj.scenario.errors import ScenarioError
from formation_mj.scenario.options import select

ROOT = Path(__file__).resolve().parents[2]
CLAIMS = load_claims(ROOT / "scenarios" / "claims.toml")


def test_every_claim_names_a_scenario_laws_robots_and_a_measure_that_exist():
    assert len({c.id for c in CLAIMS}) == len(CLAIMS) >= 10
    runner = Runner(quick=False)
    for c in CLAIMS:
        for laws in (c.controllers, *c.against):
            sc = runner.scenario(c, laws, 0)
            for law in laws.values():
                get_controller(law)
            names, roles = [r.name for r in sc.robots], [r.role for r in sc.robots]
            assert select(c.robots, names, roles), f"{c.id}: its robots select nobody"
        assert c.measure in MEASURES
        assert c.quick_duration is not None, f"{c.id} needs a shortened duration for CI"


def test_every_claim_states_its_sources_and_runs_over_seeds_that_vary():
    for c in CLAIMS:
        assert c.source.kind in ("paper", "project") and c.source.basis, c.id
        assert c.window.kind in ("paper", "project") and c.window.basis, c.id
        assert c.seeds >= 10, c.id
        assert c.quick_seeds >= 3, f"{c.id}: no interval below 3 seeds"
        for plant in ("nominal", "mujoco"):
            sc = Runner(quick=False).scenario(c, c.controllers, 0)
            assert sc.options.random_elements(plant), f"{c.id}: its seeds cannot change anything on {plant}"
        for verdict in (*c.expected.values(), *c.expected_quick.values()):
            assert verdict in VERDICTS


def test_the_variation_moves_the_start_by_seed():
    c = CLAIMS[0]
    a, b = Runner(quick=True).scenario(c, c.controllers, 0), Runner(quick=True).scenario(c, c.controllers, 1)
    assert b.seed == a.seed + 1 and a.options.start_jitter is not None


@pytest.mark.parametrize(("text", "key"), [
    ('[[claims]]\nid = "X"\n', "claims[0].test"),
    ("[defaults]\nseeds = 0\n", "defaults.seeds"),
    ('[[claims]]\nid = "X"\ntext = ""\nscenario = "a.toml"\nmeasure = "metric"\ntest = "below"\nthreshold = 1.0\n'
     'source = "paper"\nbasis = "Fig. 1"\n', "claims[0].window"),
    ('[[claims]]\nid = "X"\ntext = ""\nscenario = "a.toml"\nmeasure = "metric"\ntest = "below"\nthreshold = 1.0\n'
     'source = "guess"\nbasis = ""\nwindow = { source = "paper", basis = "" }\n', "claims[0].source"),
    ('[[claims]]\nid = "X"\ntext = ""\nscenario = "a.toml"\nmeasure = "metric"\ntest = "less_than"\nthreshold = 1.0\n'
     'source = "paper"\nbasis = ""\nwindow = { source = "paper", basis = "" }\n', "claims[0].against"),
    ('[[claims]]\nid = "X"\ntext = ""\nscenario = "a.toml"\nmeasure = "metric"\ntest = "less_than"\nthreshold = 1.0\n'
     'source = "paper"\nbasis = ""\nwindow = { source = "paper", basis = "" }\nagainst = [{}]\n', "claims[0].margin"),
    ('[[claims]]\nid = "X"\ntext = ""\nscenario = "a.toml"\nmeasure = "metric"\ntest = "below"\nthreshold = 1.0\n'
     'source = "paper"\nbasis = ""\nwindow = { source = "paper", basis = "" }\n'
     'margin = { value = 0.1, source = "paper", basis = "" }\n', "claims[0].margin"),
    ('[[claims]]\nid = "X"\ntext = ""\nscenario = "a.toml"\nmeasure = "metric"\ntest = "below"\nthreshold = 1.0\n'
     'source = "paper"\nbasis = ""\nwindow = { source = "paper", basis = "" }\nby_construction = "always"\n',
     "claims[0].by_construction"),
    ('[[claims]]\nid = "X"\ntext = ""\nscenario = "a.toml"\nmeasure = "metric"\ntest = "below"\nthreshold = 1.0\n'
     'source = "paper"\nbasis = ""\nwindow = { source = "paper", basis = "" }\nwhy = { gazebo = "x" }\n',
     "claims[0].why.gazebo"),
])
def test_malformed_claims_name_their_key(tmp_path, text, key):
    f = tmp_path / "claims.toml"
    f.write_text(text)
    with pytest.raises(ScenarioError) as exc:
        load_claims(f)
    assert exc.value.key == key and exc.value.file == str(f)


def test_robots_of_resolves_the_selector():
    from tests.audit.test_audit_verdicts import base_run, claim

    assert robots_of(claim("metric", "below", 1.0, {}), base_run()) == ["f1"]


def test_parallel_prefetch_gives_the_same_runs_as_one_process():
    from dataclasses import replace

    import numpy as np

    c = replace(next(c for c in CLAIMS if c.scenario == "triangle_line.toml"), quick_duration=0.1)
    jobs = [(c, c.controllers, "nominal", k) for k in range(2)]
    parallel = Runner(quick=True, jobs=2)
    parallel.prefetch(jobs)
    assert len(parallel.cache) == 2
    serial = Runner(quick=True)
    for job in jobs:
        a, b = parallel(*job).trajectory, serial(*job).trajectory
        assert np.array_equal(a["pose"], b["pose"]) and np.array_equal(a["command"], b["command"], equal_nan=True)


def test_a_comparison_over_seeds_that_cannot_differ_exits_2_naming_the_claim(tmp_path, capsys):
    from formation_mj.cli import main

    text = (ROOT / "scenarios" / "claims.toml").read_text().split("[[claims]]")[0].replace(
        'vary = { start_jitter = { position_m = 0.01, heading_deg = 2.0, robots = "all" } }', "")
    text += '''[[claims]]
id = "Z"
text = "no variation"
scenario = "triangle_line.toml"
robots = "followers"
controllers = { follower = "l_psi_fl" }
against = [{ follower = "kanayama_follower_absent" }]
measure = "metric"
args = { key = "position_error_rms_m" }
test = "less_than"
threshold = 1.0
source = "project"
basis = "test"
window = { source = "project", basis = "test" }
margin = { value = 0.1, source = "project", basis = "test" }
quick_duration_s = 0.1
quick_seeds = 3
'''
    f = tmp_path / "claims.toml"
    f.write_text(text.replace("kanayama_follower_absent", "l_psi_fl"))
    status = main(["audit", "--quick", "--claims", str(f), "--plant", "nominal", "--jobs", "1", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert status == 2
    assert f"error: {f}: claims[0].vary: Z: the 3 seeds" in err and "identical trajectories" in err


def test_every_comparison_states_its_margin_with_its_source():
    for c in CLAIMS:
        if c.test == "less_than":
            assert c.margin.kind in ("paper", "project") and c.margin.basis and c.margin.value > 0, c.id


def test_every_window_fits_its_full_run_and_quick_verdicts_say_where_it_does_not():
    """CI's quick audit: a claim whose window the quick run cannot hold is stored as undecidable
    (or not applicable on a plant that cannot produce the measure at all), and every other claim
    runs a window that fits."""
    for c in CLAIMS:
        full = Runner(quick=False).scenario(c, c.controllers, 0).duration
        assert not window_gap(c, full), f"{c.id}: its window does not fit its own full-length run"
        gap = window_gap(c, c.quick_duration)
        for plant, verdict in c.expected_quick.items():
            if verdict != NOT_APPLICABLE:
                assert (verdict == UNDECIDABLE) == bool(gap), (c.id, plant, verdict, gap)
        assert UNDECIDABLE not in c.expected.values(), c.id


def test_the_claims_that_cannot_fail_on_a_plant_say_so():
    by_id = {c.id: c for c in CLAIMS}
    assert set(by_id["C001-1"].by_construction) == {"nominal"}
    assert set(by_id["C004-3"].by_construction) == {"nominal"}
    assert set(by_id["C003-5"].by_construction) == {"mujoco"}
    for c in CLAIMS:
        for plant in c.by_construction:
            assert c.expected.get(plant) == BY_CONSTRUCTION, (c.id, plant)


def test_the_observer_window_and_smoothing_come_from_the_papers_observer_gain():
    """C002-4: eq. 15, e_d(t) = exp(-H t) e_d(0) with H = L B2: the window starts when the slower
    mode has decayed to 2 % (ln 50 / lambda_min), and d is averaged over the faster mode's time
    constant (1 / lambda_max), so neither depends on the run being judged."""
    import numpy as np

    from formation_mj.control.ndob import SEED002_GAIN

    lam = np.sort(np.linalg.eigvals(np.asarray(SEED002_GAIN)[:, [1, 3]]).real)
    c = next(c for c in CLAIMS if c.id == "C002-4")
    assert c.args["start"] == pytest.approx(np.log(50.0) / lam[0], abs=0.01)
    assert c.args["smooth_s"] == pytest.approx(1.0 / lam[1], abs=0.01)
