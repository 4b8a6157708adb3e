"""DC-motor actuators: the compiled `<general>` voltage form is the README's torque-speed line and rotor inertia.

tau_wheel = clip(K_w/R (clip(V, +-V_max) - K_w w), +-K_w I_max),  K_w = N K  (docs/mjcf-modeling.md §5).
The analytic side always uses the README's numbers, the MuJoCo side the compiled model, so a
mismatch in either the XML or the documentation fails.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from test_assets import ASSETS, CONTRACTS, load, mass_matrix, motor_constants, readme_numbers

ROBOTS = list(CONTRACTS)


def wheel_torque(numbers: dict[str, float], volts: np.ndarray, rate: np.ndarray) -> np.ndarray:
    """The README's DC-motor line at the wheel."""
    k_w = numbers["N"] * numbers["K"]
    v = np.clip(volts, -numbers["V_max"], numbers["V_max"])
    return np.clip(k_w / numbers["R"] * (v - k_w * rate), -k_w * numbers["I_max"], k_w * numbers["I_max"])


@pytest.mark.parametrize("robot", ROBOTS)
def test_motor_constants_match_readme(robot: str) -> None:
    numbers = readme_numbers(robot)
    model = load(robot)
    for motor in CONTRACTS[robot].motors:
        act = model.actuator(motor)
        assert act.gaintype[0] == mujoco.mjtGain.mjGAIN_FIXED and act.biastype[0] == mujoco.mjtBias.mjBIAS_AFFINE
        assert act.biasprm[0] == 0 and act.biasprm[1] == 0  # no position term: a pure back-EMF line
        assert model.actuator_ctrllimited[act.id] and model.actuator_forcelimited[act.id]
        np.testing.assert_array_equal(act.ctrlrange, [-act.ctrlrange[1], act.ctrlrange[1]])
        np.testing.assert_array_equal(act.forcerange, [-act.forcerange[1], act.forcerange[1]])
        for key, value in motor_constants(model, motor).items():
            assert value == pytest.approx(numbers[key], rel=1e-9), f"{motor} {key}"


@pytest.mark.parametrize("robot", ROBOTS)
def test_actuator_force_follows_dc_motor_line(robot: str) -> None:
    """Sweep voltage (past the ctrl limits) and wheel rate (past no-load speed) with the joint held at fixed qvel."""
    numbers = readme_numbers(robot)
    model = load(robot)
    data = mujoco.MjData(model)
    no_load = numbers["V_max"] / (numbers["N"] * numbers["K"])
    volts = np.linspace(-1.5, 1.5, 13) * numbers["V_max"]
    rates = np.linspace(-1.3, 1.3, 11) * no_load
    for motor, wheel in zip(CONTRACTS[robot].motors, CONTRACTS[robot].wheels, strict=True):
        act, dof = model.actuator(motor).id, model.joint(wheel).dofadr[0]
        gear = model.actuator_gear[act, 0]
        for v in volts:
            for w in rates:
                data.ctrl[act], data.qvel[dof] = v, w
                mujoco.mj_forward(model, data)
                expected = wheel_torque(numbers, v, w)
                assert data.actuator_force[act] * gear == pytest.approx(expected, rel=1e-9, abs=1e-12)
                # The joint receives gear * force: the wheel torque.
                assert data.qfrc_actuator[dof] == pytest.approx(expected, rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("robot", ROBOTS)
def test_rotor_inertia_is_reflected_on_the_wheel_joint(robot: str) -> None:
    """dof_armature = N^2 J_rotor and nothing on the actuator (MuJoCo keeps actuator armature out of dof_armature)."""
    numbers = readme_numbers(robot)
    model = load(robot)
    inertia = mass_matrix(model, mujoco.MjData(model))
    reflected = numbers["N"] ** 2 * numbers["J_rotor"]
    for motor, wheel in zip(CONTRACTS[robot].motors, CONTRACTS[robot].wheels, strict=True):
        dof = model.joint(wheel).dofadr[0]
        assert model.dof_armature[dof] == pytest.approx(reflected, rel=1e-9)
        assert model.actuator_armature[model.actuator(motor).id] == 0.0
        assert inertia[dof, dof] == pytest.approx(numbers["wheel_spin_inertia"] + reflected, rel=1e-3)


def _fixed_chassis(robot: str) -> mujoco.MjModel:
    """The robot alone with its free joint deleted: the chassis is welded to the world, the wheels spin in air."""
    spec = mujoco.MjSpec.from_file(str(ASSETS / robot / f"{robot}.xml"))
    spec.delete(spec.joint("root"))
    spec.option.timestep = 1e-4  # resolve the 10-20 ms motor time constants to well under 1 %
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    return spec.compile()


def _reference_spin_up(numbers: dict[str, float], volts: float, dt: float, steps: int) -> np.ndarray:
    """RK4 solution of J w' = tau_line(V, w) - b w from rest, sampled every dt (dt << J R / K_w^2)."""
    inertia = numbers["wheel_spin_inertia"] + numbers["N"] ** 2 * numbers["J_rotor"]

    def accel(w: float) -> float:
        return float(wheel_torque(numbers, volts, w) - numbers["wheel_damping"] * w) / inertia

    rate, out = 0.0, np.empty(steps)
    for i in range(steps):
        k1 = accel(rate)
        k2 = accel(rate + dt / 2 * k1)
        k3 = accel(rate + dt / 2 * k2)
        k4 = accel(rate + dt * k3)
        rate += dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        out[i] = rate
    return out


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("regime", ["linear", "current_limited"])
def test_lifted_wheel_spin_up_matches_motor_line(robot: str, regime: str) -> None:
    """J w' = tau_line(V, w) - b w with J = wheel + N^2 J_rotor (README): the rotor inertia acts in the dynamics.

    linear: V = R I_max / 2, below the current limit (a first-order lag, time constant J R / K_w^2);
    current_limited: V = V_max, a current-limited ramp first, then the same lag.
    """
    numbers = readme_numbers(robot)
    model = _fixed_chassis(robot)
    data = mujoco.MjData(model)
    volts = numbers["R"] * numbers["I_max"] / 2 if regime == "linear" else numbers["V_max"]
    k_w = numbers["N"] * numbers["K"]
    back_emf = k_w**2 / numbers["R"] + numbers["wheel_damping"]
    inertia = numbers["wheel_spin_inertia"] + numbers["N"] ** 2 * numbers["J_rotor"]
    # Current-limited ramp up to the rate where the voltage line drops below K_w I_max, then 8 time constants.
    ramp = max(0.0, volts - numbers["R"] * numbers["I_max"]) / k_w * inertia / (k_w * numbers["I_max"])
    steps = round((ramp + 8 * inertia / back_emf) / model.opt.timestep)
    data.ctrl[[model.actuator(m).id for m in CONTRACTS[robot].motors]] = volts
    dofs = [model.joint(w).dofadr[0] for w in CONTRACTS[robot].wheels]
    simulated = np.empty((steps, len(dofs)))
    for i in range(steps):
        mujoco.mj_step(model, data)
        simulated[i] = data.qvel[dofs]
    reference = _reference_spin_up(numbers, volts, model.opt.timestep, steps)
    steady = k_w * volts / numbers["R"] / back_emf
    assert reference[-1] == pytest.approx(steady, rel=1e-3)  # 8 time constants: settled
    assert np.max(np.abs(simulated - reference[:, None])) <= 0.005 * steady
