"""What a run leaves: its `RunResult` (trajectory, metrics, model), the metrics of a finished run,
and its files (metrics.json, trajectory.npz, the effective scenario, a recording)."""

from __future__ import annotations

import functools
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

import formation_mj
from formation_mj import trajectory as layout
from formation_mj.cbf.report import filter_summary, robot_filter_metrics
from formation_mj.metrics import compute_metrics, extra_metrics, formation_metrics
from formation_mj.params import RobotParams
from formation_mj.prepare import Prepared
from formation_mj.record.files import WriteError, atomic_write_text, write_json, write_npz
from formation_mj.record.video import VideoSpec
from formation_mj.safety import Bodies, annotate, contact_metrics
from formation_mj.scenario.effective import FILE_NAME as EFFECTIVE_FILE
from formation_mj.scenario.effective import effective_toml
from formation_mj.scenario.schema import Scenario
from formation_mj.sim.groups import Robot
from formation_mj.sim.recording import LoopResult


@dataclass
class RunResult:
    scenario: Scenario
    status: str
    reason: str
    trajectory: dict[str, np.ndarray]
    metrics: dict[str, Any]
    model: mujoco.MjModel
    params: list[RobotParams]
    out: Path | None = None
    effective: str = ""  # the effective scenario as TOML (what ran: written as scenario.toml)

    @property
    def ok(self) -> bool:
        return self.status == "ok"


def result_of(sc: Scenario, out: LoopResult, robots: list[Robot], prep: Prepared, bodies: Bodies,
            wall: float) -> RunResult:
    traj = dict(out.arrays)
    traj.update(robot_columns(sc, robots))
    annotate(traj, bodies, footprint_contacts=sc.plant == "nominal")
    return RunResult(sc, out.status, out.reason, traj, run_metrics(sc, out.status, out.reason, traj, wall),
                     prep.model, prep.params, effective=effective_toml(sc))


def run_metrics(sc: Scenario, status: str, reason: str, traj: dict[str, np.ndarray], wall: float) -> dict[str, Any]:
    """metrics.json of a finished run: per robot, the formation's, safety, timing and provenance."""
    sim_time = float(traj["t"][-1]) if len(traj["t"]) else 0.0
    names, roles = [r.name for r in sc.robots], [r.role for r in sc.robots]
    robot_metrics = compute_metrics(traj, roles, names, [r.controller for r in sc.robots], sc.metrics_from)
    extras = extra_metrics(traj, names, sc.metrics_from, limits=[r.limits for r in sc.robots])
    for name, extra in extras.items():
        robot_metrics[name].update(extra)
    # with the safety filter on, no contact is expected: every one counts (docs/safety-filter.md)
    safety = contact_metrics(traj, None if sc.safety_filter else sc.expected_contact)
    filtered = None
    if sc.safety_filter is not None:
        per_robot = robot_filter_metrics(traj, names, sc.control_period)
        for name, values in per_robot.items():
            robot_metrics[name].update(values)
        filtered = filter_summary(traj, per_robot, sc.safety_filter.as_data(), sc.control_period)
    return {
        "scenario": sc.name,
        "status": status,
        "collision": safety.pop("collision"),
        "reason": reason,
        "plant": sc.plant,
        "seed": sc.seed,
        "sim_time_s": sim_time,
        "wall_time_s": wall,
        "real_time_factor": sim_time / wall if wall > 0 else None,
        "robots": robot_metrics,
        "formation": formation_metrics(traj, sc.obstacles),
        **safety,
        **({"safety_filter": filtered} if filtered is not None else {}),
        "provenance": provenance(sc),
        "allow_unstable_gains": sc.allow_unstable_gains,  # the study's reason for gains outside their ranges
    }


def robot_columns(sc: Scenario, robots: list[Robot]) -> dict[str, np.ndarray]:
    """Per-robot descriptive columns stored with the trajectory (declared in formation_mj.trajectory)."""
    return layout.robot_columns({
        "robot_names": np.array([r.name for r in sc.robots]),
        "robot_types": np.array([r.robot_type for r in sc.robots]),
        "roles": np.array([r.role for r in sc.robots]),
        "leaders": np.array([r.follows or "" for r in sc.robots]),
        "controllers": np.array([r.controller for r in sc.robots]),
        "command_kind": np.array([rb.command_kind for rb in robots]),
        "voltage_limit": np.array([rb.params.motor.v_max for rb in robots]),
        "torque_limit": np.array([rb.params.motor.torque_limit for rb in robots]),
        "lookahead": np.array([rb.params.lookahead for rb in robots]),
        "body_radius": np.array([rb.params.body_radius for rb in robots]),
    })


def write_outputs(res: RunResult, out: str | Path) -> Path:
    folder = Path(out)
    write_npz(folder / "trajectory.npz", res.trajectory)
    write_json(folder / "metrics.json", res.metrics)
    atomic_write_text(folder / EFFECTIVE_FILE, res.effective)
    return folder


def write_files(res: RunResult, *, rerun: str | Path | None = None, video: str | Path | None = None,
                video_spec: VideoSpec | None = None) -> None:
    """The run's rerun recording and its video (`record.video`: MuJoCo must have been imported with an
    offscreen GL backend, see `video.select_backend`), each where asked."""
    from formation_mj.record.video import render_video

    writers = ((rerun, lambda p: write_rerun(res, p)),
               (video, lambda p: render_video(p, res.trajectory, res.model, video_spec or VideoSpec())))
    for path, write in writers:
        if path is None:
            continue
        try:
            write(path)
        except WriteError:
            raise
        except OSError as exc:  # the recording's and video's own writers: a full disk, a file-size limit
            raise WriteError(Path(path), exc) from None


def write_rerun(res: RunResult, path: str | Path) -> Path:
    from formation_mj.record.rerun_log import write_recording

    model = res.model
    bodies = {p.name: model.body(f"{p.name}/chassis").id for p in res.params}
    laws = sorted({r.controller for r in res.scenario.robots})
    return write_recording(path, res.trajectory, model=model, robot_bodies=bodies, obstacles=res.scenario.obstacles,
                           scenario_text=res.effective, metrics=res.metrics,
                           recording_name=f"{res.scenario.name}:{'+'.join(laws)}:seed{res.scenario.seed}")


@functools.cache
def git_revision() -> str:
    """The short commit of the checkout formation_mj runs from ("unknown" outside git); asked once per process."""
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, timeout=5,
                             cwd=Path(__file__).resolve().parent).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out or "unknown"


def provenance(sc: Scenario) -> dict[str, str]:
    """Versions and the scenario hash, so a result says what produced it."""
    return {"formation_mj": formation_mj.__version__, "git": git_revision(), "mujoco": mujoco.__version__,
            "scenario_sha256": sc.digest}
