"""The effective scenario: what a run actually ran, as a scenario file that runs it again.

A parsed `Scenario` keeps the validated TOML data it was built from (`Scenario.data`, after
`--controller` and sweep overrides). `effective_data` starts from that data, so the author's own
keys (angles in degrees, offsets, comments aside) survive, and writes into it every value the
runner may have changed after parsing (`--seed`, `--duration` and the metrics window it moves,
`--plant`) and the top-level defaults, so the file no longer depends on this version's defaults.
The only file paths a scenario holds are file robots' robot files, written absolute here; plugin
files, which a scenario can only name laws of, are listed with their SHA-256 in the header
comment, since a scenario file is data and never loads code itself.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import tomli_w

from formation_mj.scenario.file_robots import DEFINITION, DEFINITIONS
from formation_mj.scenario.schema import Scenario

FILE_NAME = "scenario.toml"


def effective_data(sc: Scenario) -> dict[str, Any]:
    """The TOML data that `parse_scenario` turns into a scenario equal to `sc` (round trip)."""
    data: dict[str, Any] = copy.deepcopy(dict(sc.data))
    data.update(name=sc.name, seed=sc.seed, plant=sc.plant, duration_s=sc.duration, timestep_s=sc.timestep,
                control_period_s=sc.control_period, metrics_from_s=sc.metrics_from)
    if sc.description:
        data["description"] = sc.description
    arena = dict(data.get("arena", {}))
    arena.update(half_size_m=list(sc.arena_half_size), walls=sc.walls)
    data["arena"] = arena
    if sc.safety_filter is not None:  # every setting spelled out: a filtered run is its own result
        data["safety"] = {**data.get("safety", {}), "filter": sc.safety_filter.as_data()}
    used = {}  # the robot definitions the robots name, with their files by absolute path
    for raw, spec in zip(data.get("robots", []), sc.robots, strict=True):
        if spec.robot_file is not None:  # the run folder is elsewhere: the robot file by its absolute path
            where: dict[str, Any] = {"file": spec.robot_file.file.as_posix()}
            if spec.robot_file.package_paths:
                where["package_paths"] = {k: v.as_posix() for k, v in spec.robot_file.package_paths.items()}
            if DEFINITION in raw:
                used[raw[DEFINITION]] = {**data[DEFINITIONS][raw[DEFINITION]], **where}
            else:
                raw.update(where)
            continue
        raw.setdefault("preset", spec.preset)
        raw.setdefault("fidelity", spec.fidelity)
    if DEFINITIONS in data:  # one no robot names played no part in the run
        data[DEFINITIONS] = used
    return data


def effective_toml(sc: Scenario, plugins: Mapping[Path, str] | None = None) -> str:
    """`effective_data` as TOML text, headed by a comment naming the source file and the plugin
    files (with their SHA-256) the run had loaded; `plugins` defaults to those of this process."""
    if plugins is None:
        from formation_mj.plugins import LOADED

        plugins = LOADED
    head = [f"# effective scenario of a formation-mj run of {sc.source} (sha256 {sc.digest})",
            "# run it again: formation-mj run scenario.toml" + "".join(f" --plugin {p}" for p in plugins)]
    head += [f"# plugin {p} sha256 {digest}" for p, digest in plugins.items()]
    return "\n".join(head) + "\n\n" + tomli_w.dumps(_plain(effective_data(sc)))


def _plain(value: Any) -> Any:
    """Tuples to lists, mappings to dicts: what tomli-w writes."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value
