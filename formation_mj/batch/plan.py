"""The matrix of a batch: scenario x leader law x follower law x parameter values x seed, as
run specs in a fixed order. Everything is validated here, before any run starts, so bad input
exits with status 2 having run nothing."""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from formation_mj.batch.specs import RunSpec, build_scenario, file_sha256, laws_of
from formation_mj.budget import check_batch, check_run, check_whole_periods
from formation_mj.paths import safe_join
from formation_mj.scenario.errors import ScenarioError
from formation_mj.scenario.options import refuse_on_plant
from formation_mj.scenario.schema import Scenario, load_scenario

ROLES = ("leader", "follower")


@dataclass
class Plan:
    """Specs in row order, the scenario of each spec, and what the batch varies."""

    specs: list[RunSpec]
    scenarios: list[Scenario]
    provenance: dict[str, str]
    varies_controllers: bool = False
    params: list[str] = field(default_factory=list)
    seedless: list[str] = field(default_factory=list)  # scenario files whose seeds change nothing
    not_applicable: list[str] = field(default_factory=list)  # swept variants the plant cannot express (not run)


def seeds_change_nothing(sc: Scenario, plant: str) -> bool:
    """True when a scenario has no random element on `plant`: all its seeds give one trajectory."""
    return not sc.options.random_elements(plant)


def parse_controllers(values: Sequence[str] | None, option: str = "--controller") -> dict[str, list[str]]:
    """`ROLE=a,b` arguments (repeatable) -> role -> laws, in order, without repeats."""
    out: dict[str, list[str]] = {}
    for v in values or ():
        role, sep, laws = v.partition("=")
        names = [n.strip() for n in laws.split(",") if n.strip()]
        if not sep or not names:
            raise ScenarioError(f"expected ROLE=NAME,NAME,... (e.g. follower=l_psi_fl,apf), got {v!r}", option)
        if role not in ROLES:
            raise ScenarioError(f"unknown role {role!r}; expected leader or follower", option)
        out[role] = list(dict.fromkeys([*out.get(role, []), *names]))
    return out


def code_version(provenance: Mapping[str, str], plugins: Sequence[str]) -> tuple[tuple[str, str], ...]:
    """formation_mj and MuJoCo versions, the git revision, and a hash of each plugin file."""
    out = [("formation_mj", provenance["formation_mj"]), ("git", provenance["git"]), ("mujoco", provenance["mujoco"])]
    out += [(f"plugin:{Path(p).name}", file_sha256(p)) for p in plugins]
    return tuple(out)


def plan_runs(files: Sequence[str], *, controllers: Mapping[str, Sequence[str]] | None = None,
              params: Sequence[tuple[str, Sequence[Any]]] = (), seeds: int = 1, plant: str | None = None,
              duration: float | None = None, plugins: Sequence[str] = (), rerun_dir: str | None = None,
              check_start: bool = True, video_dir: str | None = None,
              video_spec: tuple[str, int, int, int] = ("top", 640, 480, 30)) -> Plan:
    """Build and validate the run specs of a batch.

    Args:
        files: scenario files, in order.
        controllers: role -> laws compared for every robot of that role (absent: the file's own).
        params: (key path, values) swept in a Cartesian product (sweeps).
        seeds: runs per variant; run i uses the scenario's seed + i.
        plant, duration: overrides for every run (None: each scenario's own).
        plugins: plugin files (loaded here and by every worker).
        rerun_dir: folder for one rerun recording per run, or None.
        video_dir: folder for one mp4 per run, or None; video_spec: (camera, width, height, fps).
        check_start: also compile each variant's scene and check its start (no overlaps).

    Raises:
        ScenarioError: any input is invalid; nothing has run.
    """
    _check_counts(seeds, duration)
    plugin_paths = _load_plugin_files(plugins)
    from formation_mj.runner import prepare, provenance

    shared = _Shared(seeds, plant, duration, plugin_paths, rerun_dir, video_dir,
                     (str(video_spec[0]), int(video_spec[1]), int(video_spec[2]), int(video_spec[3])))
    controllers = dict(controllers or {})
    choices = [[(role, law) for law in controllers[role]] if role in controllers else [None] for role in ROLES]
    keys = [k for k, _ in params]
    specs: list[RunSpec] = []
    scenarios: list[Scenario] = []
    prov: dict[str, str] = {}
    code: tuple[tuple[str, str], ...] = ()
    seedless: list[str] = []
    not_applicable: list[str] = []
    for file in files:
        text = load_scenario(file).text  # the loader's own messages for unreadable files
        for combo in itertools.product(*choices):
            laws = tuple(c for c in combo if c is not None)
            for values in itertools.product(*(v for _, v in params)):
                overrides = tuple(zip(keys, values, strict=True))
                sc = build_scenario(file, text, laws, overrides)
                if _not_applicable(sc, shared.plant or sc.plant, str(file), overrides, not_applicable):
                    continue
                _check_budget(sc, file, shared)
                if check_start:
                    prepare(sc)
                prov = prov or provenance(sc)  # the first variant's: every run of the batch shares them
                code = code or code_version(prov, plugin_paths)
                if seeds > 1 and seeds_change_nothing(sc, plant or sc.plant) and str(file) not in seedless:
                    seedless.append(str(file))
                added = _seed_specs(shared, sc, str(file), text, laws, overrides, code, first=len(specs))
                specs += added
                scenarios += [sc] * len(added)
    _check_some_run(specs, not_applicable)
    check_batch([(s.duration, sc.timestep, len(sc.robots)) for s, sc in zip(specs, scenarios, strict=True)], "--seeds")
    _check_unique_ids(specs)
    return Plan(specs, scenarios, prov, varies_controllers=any(len(v) > 1 for v in controllers.values()), params=keys,
                seedless=seedless, not_applicable=not_applicable)


def _check_some_run(specs: Sequence[RunSpec], not_applicable: Sequence[str]) -> None:
    if not specs and not_applicable:
        raise ScenarioError(f"no variant can run: {not_applicable[0]}", "--param")


def _not_applicable(sc: Scenario, plant: str, file: str, overrides: tuple[tuple[str, Any], ...],
                    out: list[str]) -> bool:
    """True for a variant whose swept values set an option `plant` cannot express (noted in
    `out`: not applicable, not run). Such an option in the scenario itself is bad input.

    Raises:
        ScenarioError: the plant cannot express an option the sweep does not vary.
    """
    refused = sc.options.refused_on(plant)
    if refused is None:
        return False
    key = refused[0]
    swept = [(k, v) for k, v in overrides if _same_option(k, key)]
    if not swept:
        refuse_on_plant(sc.options, plant, file)
    values = ", ".join(f"{k}={v!r}" for k, v in swept)
    out.append(f"{file}: {values}: not applicable on the {plant} plant ({key}: {refused[1]} in its model)")
    return True


def _same_option(swept: str, key: str) -> bool:
    """A swept key path and a refused option's path name the same option (one holds the other)."""
    a, b = swept.replace("[", ".[").split("."), key.replace("[", ".[").split(".")
    n = min(len(a), len(b))
    return a[:n] == b[:n]


@dataclass(frozen=True)
class _Shared:
    """What every run of a batch shares: `plan_runs`' arguments."""

    seeds: int
    plant: str | None
    duration: float | None
    plugins: tuple[str, ...]
    rerun_dir: str | None
    video_dir: str | None
    video_spec: tuple[str, int, int, int]

    def duration_of(self, sc: Scenario) -> float:
        return float(self.duration) if self.duration is not None else sc.duration


def _check_counts(seeds: int, duration: float | None) -> None:
    if seeds < 1:
        raise ScenarioError(f"expected at least 1 seed, got {seeds}", "--seeds")
    if duration is not None and not duration > 0:
        raise ScenarioError(f"expected a positive duration, got {duration}", "--duration")


def _load_plugin_files(plugins: Sequence[str]) -> tuple[str, ...]:
    """The plugin files as absolute paths, loaded into this process."""
    plugin_paths = tuple(str(Path(p).resolve()) for p in plugins)
    if plugin_paths:
        from formation_mj.plugins import load_plugins

        load_plugins(plugin_paths)
    return plugin_paths


def _check_budget(sc: Scenario, file: str | Path, shared: _Shared) -> None:
    try:
        check_whole_periods(shared.duration_of(sc), sc.control_period, "duration_s")
    except ScenarioError as exc:  # --duration, against this scenario's control period
        raise ScenarioError(f"{exc.message} (the control period of {file})", "--duration") from None
    try:
        check_run(shared.duration_of(sc), sc.timestep, sc.control_period, len(sc.robots),
                  rerun=shared.rerun_dir is not None)
    except ScenarioError as exc:
        raise exc.with_file(str(file)) from None


def _seed_specs(shared: _Shared, sc: Scenario, file: str, text: str, laws: tuple[tuple[str, str], ...],
                overrides: tuple[tuple[str, Any], ...], code: tuple[tuple[str, str], ...], *,
                first: int) -> list[RunSpec]:
    """The runs of one variant, one per seed, indexed from `first`."""
    leader, follower = laws_of(sc)
    out = []
    for i in range(shared.seeds):
        spec = RunSpec(
            index=first + i, scenario_file=file, scenario_text=text, controllers=laws,
            overrides=overrides, seed=sc.seed + i, plant=shared.plant or sc.plant,
            duration=shared.duration_of(sc), plugins=shared.plugins,
            rerun=None, scenario=sc.name, sha256=sc.digest, leader_controller=leader,
            follower_controller=follower, code=code)
        if shared.rerun_dir is not None:
            spec = replace(spec, rerun=str(safe_join(Path(shared.rerun_dir).resolve(), f"{spec.run_id}.rrd")))
        if shared.video_dir is not None:
            spec = replace(spec, video=str(safe_join(Path(shared.video_dir).resolve(), f"{spec.run_id}.mp4")),
                           video_spec=shared.video_spec)
        out.append(spec)
    return out


def _check_unique_ids(specs: Sequence[RunSpec]) -> None:
    ids = [s.run_id for s in specs]
    if len(set(ids)) != len(ids):
        dup = next(i for i in ids if ids.count(i) > 1)
        raise ScenarioError(f"the batch names two runs {dup!r}: give each scenario file once", "SCENARIO")
