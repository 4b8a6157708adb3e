"""Run specs: one run of a batch as plain, picklable data. Workers rebuild the scenario from its
text (never from pickled MuJoCo objects); the resume key says when a stored result still holds."""

from __future__ import annotations

import copy
import hashlib
import json
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from formation_mj.batch.keypath import apply_overrides
from formation_mj.scenario.errors import ScenarioError
from formation_mj.scenario.schema import Scenario, parse_scenario, parse_toml, set_controllers


@dataclass(frozen=True)
class RunSpec:
    """Everything a worker needs for one run, and the labels of its row.

    Attributes:
        index: position in the batch's matrix; rows are written in this order.
        scenario_file: the path as given (error messages, the scenario's default name).
        scenario_text: the file's text; workers parse it again.
        controllers: (role, law) overrides applied to every robot of the role.
        overrides: (key path, value) pairs set in the TOML data before validation (sweeps).
        seed: the run's seed (the scenario's seed + the seed index).
        plant: `mujoco` or `nominal` (resolved: never None).
        duration: simulated seconds (resolved).
        plugins: absolute paths of plugin files every worker loads first.
        rerun: path of a rerun recording to write, or None.
        scenario: the scenario's name; sha256: of its text.
        leader_controller, follower_controller: the laws in use ('+'-joined when followers differ).
        code: versions that must match for a stored result to be reused.
        video: path of an mp4 to render the run into, or None; video_spec: its camera, size, fps.
    """

    index: int
    scenario_file: str
    scenario_text: str
    controllers: tuple[tuple[str, str], ...]
    overrides: tuple[tuple[str, Any], ...]
    seed: int
    plant: str
    duration: float
    plugins: tuple[str, ...]
    rerun: str | None
    scenario: str
    sha256: str
    leader_controller: str
    follower_controller: str
    code: tuple[tuple[str, str], ...]
    video: str | None = None
    video_spec: tuple[str, int, int, int] = ("top", 640, 480, 30)  # camera, width, height, fps

    @property
    def run_id(self) -> str:
        """A readable folder name, unique within a batch: names, seed and a digest of the rest."""
        tag = _digest([self.sha256, list(self.overrides), self.duration])[:8]
        parts = [self.scenario, self.leader_controller or "none", self.follower_controller or "none", self.plant,
                 f"s{self.seed}", tag]
        return re.sub(r"[^A-Za-z0-9_.+-]", "_", "-".join(parts))

    @property
    def key(self) -> dict[str, Any]:
        """What a stored result must match to be reused (JSON-able)."""
        return {
            "scenario_sha256": self.sha256,
            "overrides": [[k, v] for k, v in self.overrides],
            "controllers": [self.leader_controller, self.follower_controller],
            "seed": self.seed,
            "plant": self.plant,
            "duration_s": self.duration,
            "code": dict(self.code),
        }


def _digest(value: Any) -> str:
    return hashlib.sha256(json.dumps(value, sort_keys=True, default=str).encode()).hexdigest()


def build_scenario(file: str, text: str, controllers: Mapping[str, str] | Sequence[tuple[str, str]] = (),
                   overrides: Mapping[str, Any] | Sequence[tuple[str, Any]] = ()) -> Scenario:
    """Parse a scenario's text with role -> law overrides and key-path overrides, and validate it.

    Raises:
        ScenarioError: the text, an override or the result is invalid (with the file named).
    """
    data = parse_toml(text, file)
    try:
        data = copy.deepcopy(data)
        if controllers:
            set_controllers(data, dict(controllers))
        apply_overrides(data, dict(overrides))
        return parse_scenario(data, name=Path(file).stem, source=file, text=text)
    except ScenarioError as exc:
        raise exc.with_file(file) from None


def scenario_of(spec: RunSpec) -> Scenario:
    """The scenario of a spec, rebuilt from its text (what a worker runs)."""
    return build_scenario(spec.scenario_file, spec.scenario_text, spec.controllers, spec.overrides)


def laws_of(sc: Scenario) -> tuple[str, str]:
    """(leader law, follower laws '+'-joined in robot order, without repeats)."""
    leader = sc.leader.controller if sc.leader is not None else ""
    followers = list(dict.fromkeys(r.controller for r in sc.robots if r.follows is not None))
    return leader, "+".join(followers)


def file_sha256(path: str | Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()
