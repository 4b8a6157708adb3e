"""Physics-side options applied to the simulated plant only (never to `RobotParams`):
parameter variation, motor faults and external disturbances. `PhysicsEffects` applies them to a
MuJoCo model, `NominalEffects` to the nominal plant: the same draws (`draw_factors`) and the same
loads (`Disturbances`, one computation for both), so the two plants differ only in their physics.
The nominal model has no wheels, tyres, floor or motors: the options it cannot express are
refused there (`Options.refused_on`).

- Mass / inertia: the chassis body's mass and inertia tensor are scaled by (1 + eps_m), (1 + eps_J).
- Friction: the driven wheels' sliding friction (their geoms get priority over the floor, so their
  coefficient is the one used), or, for anisotropic omni wheels, the rolling-direction
  coefficient of their floor `<pair>`.
- Motor constants: K and R of each wheel motor scaled; the drive layer keeps the nominal K, R, so
  a varied motor delivers a different torque than requested.
- Faults: a weak motor's gain, back-EMF and current limit are scaled by (1 - torque_loss); a stuck
  wheel gets a dry friction far above any motor torque, so it cannot turn.
- Disturbances: `xfrc_applied` on each chassis (world frame), held over the control period;
  bearing losses add dry friction and viscous damping to the driven wheel joints.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from formation_mj.params import RobotParams
from formation_mj.robots.read_params import scratch_data, subtree_bodies
from formation_mj.scenario.options import Options, Uncertainty, select
from formation_mj.sim.mujoco_plant import MujocoPlant
from formation_mj.sim.nominal import ChassisInertials, NominalPlant

STUCK_FRICTION_FACTOR = 1e3
FACTOR_KEYS = ("mass", "inertia", "friction", "motor_k", "motor_r")


def draw_factors(u: Uncertainty, idx: Sequence[int], n: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Per parameter of `FACTOR_KEYS`, the (n,) factors of one draw: 1 + uniform(-x, x) on the
    selected robots (`fixed`: the given factor), 1 elsewhere. The draws are made in key order."""
    factors = {}
    for key in FACTOR_KEYS:
        f = np.ones(n)
        if key in u.fixed:
            f[idx] = u.fixed[key]
        elif getattr(u, key) > 0:
            f[idx] = 1.0 + rng.uniform(-getattr(u, key), getattr(u, key), len(idx))
        factors[key] = f
    return factors


def chassis_inertials(model: mujoco.MjModel, params: Sequence[RobotParams]) -> ChassisInertials:
    """Each robot's chassis body (the body an uncertainty scales and a load acts on): its mass,
    own yaw inertia and centre of mass in the robot's origin frame, at qpos0."""
    data = scratch_data(model)
    rows = []
    for p in params:
        b = model.body(f"{p.name}/chassis").id
        origin = model.site(f"{p.name}/origin").id
        o_rot = data.site_xmat[origin].reshape(3, 3)
        rot = data.ximat[b].reshape(3, 3)
        local = o_rot.T @ (data.xipos[b] - data.site_xpos[origin])
        rows.append((model.body_mass[b], (rot @ np.diag(model.body_inertia[b]) @ rot.T)[2, 2], local[0], local[1]))
    cols = np.array(rows, float).reshape(len(params), 4).T
    return ChassisInertials(*cols)


class _Loads:
    """What `Disturbances` asks of a plant's effects: its disturbance list, robot names, the
    scales of its loads (from its true masses) and where the loads go (`put_loads`)."""

    options: Options
    names: list[str]
    _dist_robots: list[np.ndarray]
    _inertia_z: np.ndarray
    _scale_cache: tuple[np.ndarray, list[np.ndarray]] | None

    def masses(self) -> np.ndarray:
        raise NotImplementedError

    def put_loads(self, rows: np.ndarray) -> None:
        raise NotImplementedError

    def _scales(self) -> list[np.ndarray]:
        """Per disturbance, (R, 3): (m, m, I_z) of the robots it acts on for a sine (an
        acceleration), 1 for a force; 0 for the others. Built again when the masses change."""
        masses = self.masses()
        if self._scale_cache is None or self._scale_cache[0] is not masses:
            scales = []
            for dist, idx in zip(self.options.disturbances, self._dist_robots, strict=True):
                scale = np.zeros((len(self.names), 3))
                scale[idx] = np.column_stack([masses[idx], masses[idx], self._inertia_z[idx]]) \
                    if dist.kind == "sine" else 1.0
                scales.append(scale)
            self._scale_cache = (masses, scales)
        return self._scale_cache[1]


class PhysicsEffects(_Loads):
    """Owns every change the options make to one plant's model and data."""

    def __init__(self, plant: MujocoPlant, options: Options, names: Sequence[str], roles: Sequence[str],
                 rng: np.random.Generator):
        self.plant, self.options, self.rng = plant, options, rng
        m = plant.model
        self.names, self.roles = list(names), list(roles)
        self.chassis = np.array([ix.root_body for ix in plant.index])
        self._mass0 = m.body_mass.copy()
        self._inertia0 = m.body_inertia.copy()
        self._friction0 = m.geom_friction.copy()
        self._pair0 = m.pair_friction.copy()
        self._gain0 = m.actuator_gainprm.copy()
        self._bias0 = m.actuator_biasprm.copy()
        self._force0 = m.actuator_forcerange.copy()
        self._wheel_geoms = [self._geoms_of(ix.actuators) for ix in plant.index]
        self._pairs = [self._pairs_of(geoms) for geoms in self._wheel_geoms]
        self._faults = sorted(options.faults, key=lambda f: f.t)
        self.factors: dict[str, np.ndarray] = {}
        self._bodies = [subtree_bodies(m, b) for b in self.chassis]
        self._dist_robots = [np.array(select(d.robots, self.names, self.roles), int) for d in options.disturbances]
        self._inertia_z = np.array([p.inertia_z for p in plant.params])
        self._masses: np.ndarray | None = None  # each robot's true mass, until uncertainty redraws it
        self._scale_cache: tuple[np.ndarray, list[np.ndarray]] | None = None
        # (R, 3) addresses of each chassis' (F_x, F_y, M_z) in the flat `xfrc_applied`, the only
        # components a disturbance sets (the others stay 0): one write per step
        self._xfrc = plant.data.xfrc_applied.reshape(-1)
        self._xfrc_at = self.chassis[:, None] * 6 + np.array([0, 1, 5])

    def _geoms_of(self, actuators: np.ndarray) -> list[int]:
        m = self.plant.model
        bodies = {int(m.jnt_bodyid[m.actuator_trnid[a, 0]]) for a in actuators}
        return [g for g in range(m.ngeom) if m.geom_bodyid[g] in bodies]

    def _pairs_of(self, geoms: list[int]) -> list[int]:
        m = self.plant.model
        return [p for p in range(m.npair) if m.pair_geom2[p] in geoms or m.pair_geom1[p] in geoms]

    # -- parameter variation -------------------------------------------------------------------
    def start(self) -> None:
        if self.options.uncertainty is not None:
            self._draw_and_apply()
        loss = self.options.wheel_loss
        if loss is not None:
            m = self.plant.model
            for i in select(loss.robots, self.names, self.roles):
                dofs = m.jnt_dofadr[m.actuator_trnid[self.plant.index[i].actuators, 0]]
                m.dof_frictionloss[dofs] += loss.frictionloss
                m.dof_damping[dofs] += loss.damping

    def _draw_and_apply(self) -> None:
        self._masses = None
        u = self.options.uncertainty
        assert u is not None  # drawn only when the options have an uncertainty
        m = self.plant.model
        idx = select(u.robots, self.names, self.roles)
        self.factors = draw_factors(u, idx, len(self.names), self.rng)
        for i in idx:
            b = self.chassis[i]
            m.body_mass[b] = self._mass0[b] * self.factors["mass"][i]
            m.body_inertia[b] = self._inertia0[b] * self.factors["inertia"][i]
            if "friction" in u.fixed or u.friction > 0:
                for g in self._wheel_geoms[i]:
                    m.geom_priority[g] = 2
                    m.geom_friction[g, 0] = self._friction0[g, 0] * self.factors["friction"][i]
                for p in self._pairs[i]:
                    m.pair_friction[p, 1] = self._pair0[p, 1] * self.factors["friction"][i]
            self._set_motors(i)

    def _set_motors(self, i: int) -> None:
        m = self.plant.model
        fk, fr = self.factors.get("motor_k", np.ones(1))[i], self.factors.get("motor_r", np.ones(1))[i]
        for a in self.plant.index[i].actuators:
            m.actuator_gainprm[a, 0] = self._gain0[a, 0] * fk / fr
            m.actuator_biasprm[a, 2] = self._bias0[a, 2] * fk * fk / fr
            m.actuator_forcerange[a] = self._force0[a] * fk

    def masses(self) -> np.ndarray:
        """(R,) each robot's true mass [kg], its whole subtree: summed again only after the
        uncertainty redraws the masses."""
        if self._masses is None:
            m = self.plant.model
            self._masses = np.array([float(sum(m.body_mass[b] for b in bodies)) for bodies in self._bodies])
        return self._masses

    # -- every control step --------------------------------------------------------------------
    def before_step(self, t: float) -> None:
        """Redraws and faults due at t; the disturbances of all worlds are `Disturbances.apply`."""
        u = self.options.uncertainty
        if u is not None and u.resample == "step":
            self._draw_and_apply()
        while self._faults and self._faults[0].t <= t + 1e-12:
            self._apply_fault(self._faults.pop(0))

    def _apply_fault(self, fault) -> None:
        m = self.plant.model
        i = self.names.index(fault.robot)
        a = self.plant.index[i].actuators[fault.wheel]
        keep = 1.0 - fault.torque_loss
        m.actuator_gainprm[a, 0] *= keep
        m.actuator_biasprm[a, 2] *= keep
        m.actuator_forcerange[a] *= keep
        if fault.kind == "stuck":
            dof = m.jnt_dofadr[m.actuator_trnid[a, 0]]
            limit = float(self._force0[a, 1] * m.actuator_gear[a, 0])
            m.dof_frictionloss[dof] = STUCK_FRICTION_FACTOR * limit

    def put_loads(self, rows: np.ndarray) -> None:
        self._xfrc[self._xfrc_at] = rows


class NominalEffects(_Loads):
    """The options of the paper's model on a `NominalPlant`: mass and inertia errors (drawn as in
    MuJoCo, from the same stream) and the external loads (`Disturbances`), handed to the plant."""

    def __init__(self, plant: NominalPlant, options: Options, names: Sequence[str], roles: Sequence[str],
                 rng: np.random.Generator):
        self.plant, self.options, self.rng = plant, options, rng
        self.names, self.roles = list(names), list(roles)
        self.factors: dict[str, np.ndarray] = {}
        self._dist_robots = [np.array(select(d.robots, self.names, self.roles), int) for d in options.disturbances]
        self._inertia_z = np.array([p.inertia_z for p in plant.params])
        self._scale_cache = None
        self.loads: np.ndarray | None = None  # (R, 3) for the next `NominalPlant.advance`; None: none

    def start(self) -> None:
        if self.options.uncertainty is not None:
            self._draw_and_apply()

    def _draw_and_apply(self) -> None:
        u = self.options.uncertainty
        assert u is not None  # drawn only when the options have an uncertainty
        self.factors = draw_factors(u, select(u.robots, self.names, self.roles), len(self.names), self.rng)
        self.plant.set_inertia_factors(self.factors["mass"], self.factors["inertia"])

    def masses(self) -> np.ndarray:
        """(R,) each robot's true mass [kg] (a new array after each redraw)."""
        return self.plant.mass

    def before_step(self, t: float) -> None:
        """Redraws due at t (the loads of all worlds are `Disturbances.apply`)."""
        u = self.options.uncertainty
        if u is not None and u.resample == "step":
            self._draw_and_apply()

    def put_loads(self, rows: np.ndarray) -> None:
        self.loads = rows


class Disturbances:
    """The external loads of the worlds of a batch, computed once per control step for all worlds
    with the same disturbance list (one scenario text) as (rows, 3) arrays on (F_x, F_y, M_z), and
    written to each world's `xfrc_applied` (one write per world). Every operation is row by row, so
    a world's loads are those it has alone (a batch of one)."""

    def __init__(self, effects: Sequence[_Loads]):
        groups: dict[tuple, list[_Loads]] = {}
        for e in effects:
            if e.options.disturbances:
                groups.setdefault(e.options.disturbances, []).append(e)
        self._groups = list(groups.items())
        # per group: each member's rows in the stacked (rows, 3) loads
        self._rows = []
        for members in groups.values():
            ends = np.cumsum([len(e.names) for e in members]).tolist()
            self._rows.append([slice(end - len(e.names), end) for e, end in zip(members, ends, strict=True)])
        # per group: the members' scale lists it was stacked from (held, so `is` can tell a new one)
        self._stacked: list[tuple[list[list[np.ndarray]], list[np.ndarray]]] = [([], []) for _ in self._groups]

    def apply(self, t: float) -> None:
        """Every disturbance at t, added in the scenario's order."""
        for g, (dists, members) in enumerate(self._groups):
            rows = self._rows[g]
            force = np.zeros((rows[-1].stop, 3))
            for dist, scale in zip(dists, self._scales(g, members), strict=True):
                if dist.kind == "sine":
                    # mass x (a sin(.)), as the robot's true mass times the disturbing acceleration
                    force += scale * (np.asarray(dist.accel) * np.sin(2 * np.pi * dist.freq_hz * t + dist.phase))
                elif dist.t_start <= t < dist.t_end:
                    force += scale * (dist.force[0], dist.force[1], dist.torque)
            for e, mine in zip(members, rows, strict=True):
                e.put_loads(force[mine])

    def _scales(self, g: int, members: Sequence[_Loads]) -> list[np.ndarray]:
        """Per disturbance, the members' `_scales` stacked; stacked again only when one changed."""
        own = [e._scales() for e in members]
        were, stacked = self._stacked[g]
        if len(were) != len(own) or any(a is not b for a, b in zip(were, own, strict=True)):
            stacked = own[0] if len(own) == 1 else [np.concatenate(per_world) for per_world in zip(*own, strict=True)]
            self._stacked[g] = (own, stacked)
        return stacked


def cut_motors(plant: MujocoPlant, robot: int) -> None:
    """A failed drive: zero voltage (the motors brake through their back-EMF)."""
    plant.apply_voltages(robot, np.zeros(len(plant.index[robot].actuators)))
