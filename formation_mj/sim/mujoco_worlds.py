"""The MuJoCo plants of a batch read and checked as one: every world's sensors, joint positions,
motor forces and contacts are gathered with one numpy call per kind, so that the per-world Python
of a control step is its `mj_step` call and its control write, not some 25 numpy calls each.

A plant alone reads itself through a set of one (`MujocoPlant.state_arrays` and the others).
Every operation is row by row, so a world's numbers are the same in any set.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import mujoco
import numpy as np

if TYPE_CHECKING:
    from formation_mj.sim.mujoco_plant import MujocoPlant

NO_CONTACTS = np.zeros((0, 3))
COS_TIPPED = float(np.cos(np.radians(45.0)))  # a chassis tilted more than 45 deg has tipped over


def _offsets(sizes: Sequence[int]) -> np.ndarray:
    return np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(int)


class MujocoWorlds:
    """W MuJoCo plants (one per world, any robots) whose robots are the rows of one stacked set,
    world after world; the buffers read are views that never move, so a read is a concatenation.

    Attributes:
        pos3, quat: (R, 3) chassis positions and (R, 4) orientations of the last `state_arrays`.
        wheel_pad: (R, W_max) True past a robot's wheels.
    """

    def __init__(self, plants: Sequence[MujocoPlant]):
        self.plants = list(plants)
        self.robot_names = [ix.name for p in self.plants for ix in p.index]
        self._first_row = _offsets([len(p.index) for p in self.plants])
        index = [ix for p in self.plants for ix in p.index]
        self._w_max = w_max = max(len(ix.actuators) for ix in index)
        pad = lambda rows, fill: np.array([np.pad(np.asarray(r, float), (0, w_max - len(r)), constant_values=fill)  # noqa: E731
                                           for r in rows])
        self.wheel_pad = np.array([[j >= len(ix.actuators) for j in range(w_max)] for ix in index])
        self._padded = bool(self.wheel_pad.any())
        self._datas = [p.data for p in self.plants]
        self._sensordata = [p.data.sensordata for p in self.plants]
        self._qpos, self._qvel = [p.data.qpos for p in self.plants], [p.data.qvel for p in self.plants]
        self._force = [p.data.actuator_force for p in self.plants]
        self._warnings = [p.data.warning.number for p in self.plants]  # views: the counts as MuJoCo updates them
        sens = _offsets([len(s) for s in self._sensordata])
        qpos, nu = _offsets([p.model.nq for p in self.plants]), _offsets([p.model.nu for p in self.plants])
        self._q_starts, self._v_starts = qpos, _offsets([p.model.nv for p in self.plants])
        per_row = lambda starts: np.repeat(starts, [len(p.index) for p in self.plants])[:, None]  # noqa: E731
        # one gather of the concatenated sensordata: pos (3), quat (4), u, w, omega, wheel rates, steer
        self._gather = np.array([
            [*range(ix.pos.start, ix.pos.stop), *range(ix.quat.start, ix.quat.stop), ix.vel.start,
             ix.vel.start + 1, ix.gyro.start + 2, *np.pad(ix.wheel_vel, (0, w_max - len(ix.wheel_vel))),
             max(ix.steer_pos, 0)] for ix in index]) + per_row(sens)
        self._check_gather = self._gather[:, [0, 1, 4, 5]].copy()  # x, y, q_x, q_y of each chassis
        self._has_steer = np.array([ix.steer_pos >= 0 for ix in index])
        # qpos of each driven wheel's hinge, in the wheel order of the rates (padding reads qpos[0])
        self._wheel_qpos = pad([[p.model.jnt_qposadr[p.model.actuator_trnid[a, 0]] for a in ix.actuators]
                                for p in self.plants for ix in p.index], 0).astype(int) + per_row(qpos)
        self._wheel_force = pad([ix.actuators for ix in index], 0).astype(int) + per_row(nu)
        self._gears = pad([ix.gears for ix in index], np.nan)
        # the footprint owner (robot or static body, -1: none) of every geom of every world, and
        # each world's first geom in that table
        self._owner = np.concatenate([p.owner for p in self.plants])
        self._geom_starts = _offsets([p.model.ngeom for p in self.plants])
        self.pos3, self.quat = np.zeros((len(index), 3)), np.zeros((len(index), 4))
        self._sd, self._q, self._v = self._sensordata[0], self._qpos[0], self._qvel[0]
        self._f, self._w = self._force[0], self._warnings[0]
        self.read()

    def read(self) -> None:
        """Take every plant's buffers as they are now, one concatenation per kind: the loop calls
        this after each physics step, and the reads below use it until the next. A set of one
        plant reads its buffers in place (no copy), so a plant alone is always current."""
        if len(self.plants) == 1:  # set once in __init__: the buffers themselves
            return
        self._sd, self._q, self._v = (np.concatenate(self._sensordata), np.concatenate(self._qpos),
                                      np.concatenate(self._qvel))
        self._f, self._w = np.concatenate(self._force), np.concatenate(self._warnings)

    def state_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every robot's state from the sensors in one gather; also sets `pos3` and `quat`.

        Returns:
            (R, 6) rows (x, y, theta, u, w, omega); (R, W_max) wheel rates, NaN past a robot's
            wheels; (R,) steering angles (0 for robots without steering).
        """
        g = self._sd[self._gather]
        q = self.quat = g[:, 3:7]
        self.pos3 = g[:, :3]
        rows = np.empty((len(g), 6))
        rows[:, :2] = g[:, :2]
        rows[:, 2] = np.arctan2(2.0 * (q[:, 0] * q[:, 3] + q[:, 1] * q[:, 2]), 1.0 - 2.0 * (q[:, 2] ** 2 + q[:, 3] ** 2))
        rows[:, 3:] = g[:, 7:10]
        rates = g[:, 10:10 + self._w_max]
        if self._padded:
            rates[self.wheel_pad] = np.nan
        return rows, rates, np.where(self._has_steer, g[:, -1], 0.0)

    def wheel_angles(self) -> np.ndarray:
        """(R, W_max) driven-wheel joint angles [rad] (NaN padding): the wheels as simulated."""
        angles = self._q[self._wheel_qpos]
        angles[self.wheel_pad] = np.nan
        return angles

    def delivered_torques(self) -> np.ndarray:
        """(R, W_max) wheel torques the motors delivered in the last physics step [N m], NaN past a
        robot's wheels."""
        return self._f[self._wheel_force] * self._gears

    def chassis_contacts(self) -> list[np.ndarray]:
        """Per world, (m, 3) rows (body a, body b, penetration depth [m]), a < b, one per pair of
        footprint geoms' owners in contact now (depth of the pair's deepest contact, -dist)."""
        counts = [d.ncon for d in self._datas]
        out = [NO_CONTACTS] * len(self.plants)
        if not any(counts):
            return out
        geoms = [d.contact.geom for d in self._datas]
        if len(geoms) > 1:
            geoms = [np.concatenate(geoms) + np.repeat(self._geom_starts, counts)[:, None]]
        # the usual step has wheels on the floor only: no contact between two footprint geoms
        if not (self._owner[geoms[0]].min(axis=1) >= 0).any():
            return out
        return [_touching(p) if n else NO_CONTACTS for p, n in zip(self.plants, counts, strict=True)]

    def problems(self, arena_half_size: np.ndarray) -> list[str | None]:
        """Per world, why its run must stop (NaN, MuJoCo warning, tipped over, left the arena), else
        None; `arena_half_size` is (R, 2), each robot's world's (or one row for all)."""
        g = self._sd[self._check_gather]  # x, y, q_x, q_y of each chassis
        up = 1.0 - 2.0 * (g[:, 2] ** 2 + g[:, 3] ** 2)  # world-z component of each body z axis
        tipped = up < COS_TIPPED
        out = np.abs(g[:, :2]) > arena_half_size
        # whole-array reductions first: the usual step has nothing to report
        if math.isfinite(float(self._q.sum() + self._v.sum())) and not (self._w.any() or tipped.any() or out.any()):
            return [None] * len(self.plants)
        return [self._problem(j, tipped, out.any(axis=1)) for j in range(len(self.plants))]

    def _problem(self, j: int, tipped: np.ndarray, out: np.ndarray) -> str | None:
        d = self._datas[j]
        t = float(d.time)
        if not math.isfinite(float(self._qpos[j].sum() + self._qvel[j].sum())):
            return "NaN or Inf in the simulation state"
        if self._warnings[j].any():
            w = int(self._warnings[j].nonzero()[0][0])
            return f"MuJoCo warning {mujoco.mjtWarning(w).name} at t = {t:.3f} s"
        rows = slice(self._first_row[j], self._first_row[j] + len(self.plants[j].index))
        for bad, what in ((tipped[rows], "tipped over"), (out[rows], "left the arena")):
            if bad.any():
                return f"robot {self.robot_names[rows.start + int(np.argmax(bad))]!r} {what} at t = {t:.3f} s"
        return None


def _touching(plant: MujocoPlant) -> np.ndarray:
    """(m, 3) `MujocoWorlds.chassis_contacts` rows of one plant."""
    c = plant.data.contact
    owner = plant.owner[c.geom]
    low = owner.min(axis=1)
    keep = (low >= 0) & (low < plant.n_robots) & (owner[:, 0] != owner[:, 1])
    if not keep.any():
        return NO_CONTACTS
    ab = np.sort(owner[keep], axis=1)
    n = plant.n_bodies
    key, inverse = np.unique(ab[:, 0] * n + ab[:, 1], return_inverse=True)
    depth = np.full(len(key), -np.inf)
    np.maximum.at(depth, inverse, -c.dist[keep])
    return np.column_stack([key // n, key % n, depth])
