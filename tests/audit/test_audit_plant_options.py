"""A claim whose scenario or `vary` sets an option the plant cannot express is `not applicable`
on that plant, with the option named (never run with the option ignored)."""

from formation_mj.audit import evaluate, load_claims, refused_on
from formation_mj.audit.verdicts import NOT_APPLICABLE

CLAIM = '''[defaults]
seeds = 10
quick_seeds = 3
vary = { start_jitter = { position_m = 0.01, heading_deg = 2.0, robots = "all" }, uncertainty = { friction = 0.1 } }

[[claims]]
id = "Z"
text = "the followers keep their slots"
scenario = "triangle_line.toml"
robots = "followers"
measure = "metric"
args = { key = "position_error_rms_m" }
test = "below"
threshold = 0.05
source = "project"
basis = "test"
window = { source = "project", basis = "test" }
quick_duration_s = 0.05
'''


def test_a_varied_friction_is_not_applicable_on_the_nominal_plant(tmp_path):
    f = tmp_path / "claims.toml"
    f.write_text(CLAIM)
    claims = load_claims(f)
    assert refused_on(claims[0], "mujoco") is None
    (v,) = evaluate(claims, quick=True, plants=("nominal",))
    assert v.verdict == NOT_APPLICABLE
    assert "`uncertainty.friction`" in v.detail and "nominal" in v.detail
