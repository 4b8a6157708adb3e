"""A law's array form (the law's class itself) gives the runs the generic adapter (`StepLaws`: each
robot's `step`) gives, and fails as clearly; a law in the per-robot form (`step` only) runs through
`StepLaws`; a `Drive` of n robots is n drives of one robot."""

from pathlib import Path

import numpy as np
import pytest
import tomllib

from formation_mj.bench.measure import formation_scenario
from formation_mj.control.base import Command, Controller, RobotState, StepLaws, batch_law
from formation_mj.control.controllers import register_controller
from formation_mj.control.laws.kanayama import Kanayama
from formation_mj.control.laws.l_psi_fl import LPsiFL
from formation_mj.robots.carlike_drive import CarlikeDrive
from formation_mj.robots.drive import Drive, DriveGains
from formation_mj.runner import prepare, run
from formation_mj.scenario.schema import parse_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def _limited_with_changes() -> dict:
    """Followers whose speed limits bind, one of them on the virtual leader, and a formation change."""
    sc = formation_scenario("diffdrive", 4, duration=1.5)
    for rb in sc["robots"][1:]:
        rb["limits"] = {"v_max": 0.11, "omega_max": 0.3}
        rb.pop("velocity", None)  # start at rest: the limits bind while they catch up
    sc["robots"][1]["follows"] = "virtual"
    sc["formation_changes"] = [{"t_s": 0.5, "robot": "f2", "l_d": 0.4, "psi_d": 3.0}]
    return sc


def _triangle_with_noise_and_radio() -> dict:
    text = (SCENARIOS / "triangle_line.toml").read_text() + """
[sensors]
position_noise_m = 0.002
[communication]
delay_s = 0.05
packet_loss = 0.2
"""
    data = tomllib.loads(text)
    data["duration_s"], data["metrics_from_s"] = 2.0, 1.0
    return data


CASES = {
    "diffdrive grid": lambda: formation_scenario("diffdrive", 5, duration=1.0),
    "omni grid": lambda: formation_scenario("omni", 5, duration=1.0),
    "limits, virtual leader, formation change": _limited_with_changes,
    "sensor noise and radio": _triangle_with_noise_and_radio,
    "nominal plant": lambda: {**formation_scenario("diffdrive", 5, duration=1.0), "plant": "nominal"},
}


@register_controller("test_step_kanayama")
class StepKanayama(Kanayama):
    """Kanayama with `step` overridden (by its own block of one): the loop runs it through `StepLaws`."""

    def step(self, obs):
        return super().step(obs)


@register_controller("test_step_l_psi_fl")
class StepLPsiFL(LPsiFL):
    """l_psi_fl with `step` overridden (by its own block of one): the loop runs it through `StepLaws`."""

    def step(self, obs):
        return super().step(obs)


def _through_step(data: dict) -> dict:
    """The scenario with its array-form laws replaced by the same laws run robot by robot."""
    rename = {"kanayama": "test_step_kanayama", "l_psi_fl": "test_step_l_psi_fl"}
    data = {**data, "robots": [{**rb, "controller": rename.get(rb["controller"], rb["controller"])}
                               for rb in data["robots"]]}
    data["controllers"] = {rename.get(k, k): v for k, v in data.get("controllers", {}).items()}
    return data


@pytest.mark.parametrize("case", list(CASES))
def test_array_form_and_generic_adapter_give_the_same_run(case):
    data = CASES[case]()
    fast, slow = run(parse_scenario(data, name=case)), run(parse_scenario(_through_step(data), name=case))
    assert fast.ok and slow.ok
    for key, a in fast.trajectory.items():
        if key == "controllers":  # the registry names, which differ by construction
            continue
        b = slow.trajectory[key]
        if a.dtype.kind == "f":
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-9, equal_nan=True, err_msg=key)
        else:
            assert np.array_equal(a, b), key
    if case.startswith("limits"):
        assert fast.trajectory["input_saturated"][:, 1:].any()  # the limits did bind
        assert fast.trajectory["l_d"][-1, 2] == 0.4


def _params(robot_type: str) -> list:
    sc = parse_scenario({
        "reference": {"type": "line", "start": [0, 0], "heading": 0, "speed": 0.1},
        "robots": [{"name": "r0", "type": robot_type, "pose": [0, 0, 0], "controller": "kanayama"},
                   {"name": "r1", "type": robot_type, "preset": "seed002" if robot_type == "diffdrive" else "default",
                    "pose": [-1, 0, 0], "controller": "gao_smc" if robot_type == "carlike" else "l_psi_fl",
                    "follows": "r0", "l_d": 1.0, "psi_d": 3.14}],
    })
    return prepare(sc).params


# (kind, width, acceleration policy) of every command a robot type's drive takes
DRIVE_CASES = [("diffdrive", "velocity", 2, "direct"), ("diffdrive", "acceleration", 2, "direct"),
               ("diffdrive", "acceleration", 2, "track"), ("diffdrive", "wrench", 2, "direct"),
               ("omni", "velocity", 2, "direct"), ("omni", "velocity", 3, "direct"),
               ("omni", "acceleration", 3, "track"), ("omni", "wrench", 3, "direct"),
               ("carlike", "velocity", 2, "direct"), ("carlike", "acceleration", 2, "track"),
               ("carlike", "acceleration", 2, "mixed"), ("carlike", "drive_steer", 2, "direct")]


@pytest.mark.parametrize(("robot_type", "kind", "width", "policy"), DRIVE_CASES)
def test_drive_of_n_robots_is_n_drives_of_one(robot_type, kind, width, policy):
    """Bit for bit, through motor saturation and wheel slip: the rows of one `Drive` never mix."""
    params = _params(robot_type)
    second = "direct" if policy == "mixed" else policy
    gains = [DriveGains(acceleration="track" if policy == "mixed" else policy),
             DriveGains(k_v=5.0, k_i=0.0, k_slip=0.0, acceleration=second)]
    cls = CarlikeDrive if robot_type == "carlike" else Drive
    drives = [cls(p, g, control_period=0.01) for p, g in zip(params, gains, strict=True)]
    bank = cls.stack(drives)
    rng = np.random.default_rng(1)
    w = params[0].n_wheels
    saturated = slipping = 0
    for _ in range(200):
        rows = np.column_stack([rng.normal(size=(2, 3)), rng.uniform(-1, 1, (2, 1)), rng.uniform(-0.1, 0.1, (2, 1)),
                                rng.uniform(-3, 3, (2, 1))])
        # wheels rolling, or far from it (traction control acts); commands the motors meet, or beyond them
        rolling = np.einsum("nwk,nk->nw", bank.rolling, rows[:, 3:6])
        rates = rolling + rng.uniform(-1, 1, (2, w)) * rng.choice([0.1, 40.0])
        steer = rng.uniform(-0.5, 0.5, 2)
        cmd = rng.uniform(-1, 1, (2, width)) * rng.choice([0.05, 2.0]) * ([1.0, 3.0] if width == 2 else [1.0, 1.0, 3.0])
        tau = bank.wheel_torques(kind, cmd, rows, rates, steer)
        volts = bank.motor_voltages(tau, rates)
        for j, d in enumerate(drives):
            s = RobotState(*rows[j], wheel_rates=rates[j], steer=steer[j])
            t_j = d.torques(Command(kind, cmd[j]), s)
            np.testing.assert_array_equal(tau[j], t_j)
            np.testing.assert_array_equal(volts[j], d.voltages(t_j, rates[j]))
            assert (bank.saturated[j], bank.slipping[j]) == (d.saturated[0], d.slipping[0])
            if robot_type == "carlike":
                np.testing.assert_array_equal(bank.steer_command[j], d.steer_command[0])
        saturated += int(bank.saturated.sum())
        slipping += int(bank.slipping.sum())
    assert 0 < saturated < 400  # the anti-windup branch was exercised, both ways
    assert robot_type == "carlike" or 0 < slipping < 400  # traction control too (car-like robots have none)


@register_controller("test_faulty_batch")
class FaultyBatchLaw(Controller):
    role = "follower"
    defaults = {"mode": "raise"}

    def setup(self):
        self.mode, self.k = self.members[0].gains["mode"], 0

    def step_rows(self, obs):
        self.k += 1
        out = np.zeros((len(obs.own), 2))
        if self.mode == "raise" and self.k > 3:
            raise RuntimeError("boom")
        if self.mode == "nan" and self.k > 2:
            out[1, 0] = np.nan
        return out[:1] if self.mode == "shape" else out


@pytest.mark.parametrize(("mode", "words"), [("raise", ["raised RuntimeError", "step 3", "'f1', 'f2'"]),
                                             ("nan", ["non-finite", "robot 'f2'", "step 2"]),
                                             ("shape", ["shape (1, 2)"])])
def test_a_failing_batch_law_fails_the_run_naming_law_robot_and_step(mode, words):
    sc = formation_scenario("diffdrive", 3, duration=0.5)
    for rb in sc["robots"][1:]:
        rb["controller"] = "test_faulty_batch"
    sc["controllers"] = {"test_faulty_batch": {"mode": mode}}
    res = run(parse_scenario(sc))
    assert not res.ok
    for word in words:
        assert word in res.reason
    assert "test_faulty_batch" in res.reason


OVERRIDE_CALLS: list[float] = []


@register_controller("test_lpsi_override")
class Override(LPsiFL):
    def step(self, obs):
        OVERRIDE_CALLS.append(obs.t)
        return Command("velocity", np.zeros(2))


def test_a_subclass_that_overrides_step_runs_its_own_step():
    OVERRIDE_CALLS.clear()
    sc = formation_scenario("diffdrive", 3, duration=0.1)
    for rb in sc["robots"][1:]:
        rb["controller"] = "test_lpsi_override"
    res = run(parse_scenario(sc))
    assert res.ok and len(OVERRIDE_CALLS) == 2 * 11
    assert np.all(res.trajectory["command"][:, 1:, :2] == 0.0)


def test_which_form_a_law_runs_in():
    """The class's array form where it (or a base) writes `step_rows` and no class below overrides
    `step`; a law of the per-robot form (`step` only) and a subclass overriding `step` run through
    `StepLaws`."""
    params = _params("diffdrive")[1]
    made = lambda cls: [cls(params, control_period=0.01) for _ in range(2)]  # noqa: E731
    for cls in (LPsiFL, FaultyBatchLaw):
        block = batch_law(made(cls))
        assert type(block) is cls and len(block.members) == 2
    for cls in (StepLPsiFL, Override):
        assert isinstance(batch_law(made(cls)), StepLaws)


def test_the_old_two_class_array_form_is_refused_loudly():
    with pytest.raises(TypeError, match="array form is the class itself"):
        class OldForm(Controller):
            @classmethod
            def batch(cls, laws):
                return None
