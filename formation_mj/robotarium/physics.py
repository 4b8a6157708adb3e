"""The MuJoCo side of the facade: a `Simulation` of external GTernal robots, stepped one TIME_STEP
(33 physics steps of 1 ms) per script step with (v, omega) commands tracked by the drive layer."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from formation_mj.robotarium import scene
from formation_mj.robotarium.constants import Constants as C
from formation_mj.robotarium.sensors import MujocoSensors, Truth
from formation_mj.scenario.errors import ScenarioError
from formation_mj.simulation import Sample, Simulation
from formation_mj.viewer import has_display

PHYSICS_TIMESTEP = 0.001  # s: TIME_STEP = 33 of them, exactly the original's control period


class PhysicsPlant:
    """Robots on MuJoCo physics; `poses` (3, N) and `contacts` (robot pairs, robot-wall pairs) now."""

    def __init__(self, poses: np.ndarray, obstacles: np.ndarray | None, seed: int, viewer: bool, real_time: bool):
        plants: list[Any] = []
        try:
            self.scenario = scene.scenario(poses, obstacles, seed, PHYSICS_TIMESTEP)
            self.sim = Simulation(self.scenario, open_ended=True, on_start=plants.append)
            sample = self.sim.reset()
        except ScenarioError as exc:  # robot i is robots[i]: the column of initial_conditions
            raise AssertionError(f"Initial conditions cannot be placed on physics: {exc.message} "
                                 f"({exc.key.replace('robots[', 'column ').replace('].pose', '')})") from None
        self.names = scene.robot_names(poses.shape[1])
        self.plant = plants[0]
        self.sensors = MujocoSensors(self.plant.model, self.names)
        import mujoco  # the field set above must reach the sensors before the first reading

        mujoco.mj_forward(self.plant.model, self.plant.data)
        self.viewer = _open_viewer(self.plant) if viewer else None
        self.real_time, self._last_wall = real_time, time.perf_counter()
        self._read(sample)

    def _read(self, sample: Sample) -> None:
        self.poses = np.asarray(sample.pose[0], float).T.copy()
        self.contacts = (int(sample.robot_contacts[0]), int(sample.obstacle_contacts[0]))
        self.status = str(sample.status[0])

    def truth(self) -> Truth:
        return self.sensors.truth(self.plant.data)

    def step(self, velocities: np.ndarray) -> None:
        if self.status != "ok":
            raise RuntimeError(f"the physics stopped: {self.sim.result()[0].reason}")
        self._read(self.sim.step({"velocity": velocities.T[None]}))
        if self.viewer is not None:
            self._show()

    def _show(self) -> None:
        assert self.viewer is not None
        self.viewer.sync()
        if self.real_time:  # the viewer is paced to TIME_STEP of wall time per step
            lag = C.TIME_STEP - (time.perf_counter() - self._last_wall)
            if lag > 0:
                time.sleep(lag)
            self._last_wall = time.perf_counter()

    def write(self, folder: Path, recording: bool, counts: dict[str, Any]) -> None:
        """metrics.json (with the Robotarium's `counts` under `robotarium`), trajectory.npz and
        scenario.toml in `folder`; robotarium.rrd when `recording`."""
        self.sim.result(out=folder, rerun=folder / "robotarium.rrd" if recording else None)
        metrics = folder / "metrics.json"
        data = json.loads(metrics.read_text())
        data["robotarium"] = counts
        metrics.write_text(json.dumps(data, indent=2) + "\n")

    def close(self) -> None:
        if self.viewer is not None:
            self.viewer.close()
            self.viewer = None


def _open_viewer(plant: Any) -> Any:
    """MuJoCo's passive viewer on the scene where a display exists, else None (a recording is written)."""
    if not has_display():
        return None
    import mujoco.viewer

    return mujoco.viewer.launch_passive(plant.model, plant.data)
