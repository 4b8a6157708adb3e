"""The paper-claims audit: does each seed's checkable claim hold on the nominal plant and in MuJoCo?

`scenarios/claims.toml` lists the claims (`audit/claims.py`): each names a scenario, the laws, a
measure of the run (`audit/measures.py`), the robots it covers, a test with its threshold, where
threshold and window come from, how many seeds it runs and what varies between them, and the
verdict last measured on each plant for the full-length runs (`expected`) and the shortened CI
runs (`expected_quick`). `formation-mj audit` runs every claim over its seeds, decides at
alpha = 0.05 (`audit/verdicts.py`), and writes `audit.md`; it exits 1 when a verdict differs from
its expectation. In quick mode a claim whose window the shortened run cannot hold, or whose test
cannot reach alpha with the quick seeds, is `undecidable in --quick`; a plant that makes a claim
true whatever the law does gives `not applicable (by construction)`. A claim that fails under
physics is a finding, not a bug. docs/audit.md explains the rules and records every verdict change.
"""

from __future__ import annotations

import sys
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from formation_mj.audit.claims import PLANTS, Claim, Source, load_claims, merge_tables
from formation_mj.audit.measures import MEASURES, EmptyWindow, NotApplicable, plant_cannot
from formation_mj.audit.verdicts import (
    BY_CONSTRUCTION,
    FAILS,
    HOLDS,
    INCONCLUSIVE,
    LEVEL,
    NOT_APPLICABLE,
    UNDECIDABLE,
    decide,
    nearest_flips,
    threshold_candidates,
)
from formation_mj.audit.windows import truncated, window_gap, window_start
from formation_mj.record.files import atomic_write_text
from formation_mj.resources import scenario_dir
from formation_mj.scenario.errors import ScenarioError
from formation_mj.scenario.options import select
from formation_mj.stats import t_interval

__all__ = ["MEASURES", "PLANTS", "Claim", "Source", "Verdict", "evaluate", "load_claims", "report", "run_audit"]



@dataclass
class Run:
    """What a claim needs of one run."""

    ok: bool
    reason: str
    trajectory: Mapping[str, np.ndarray]
    metrics: Mapping[str, Any]
    metrics_from: float = 0.0  # start of the metrics' RMS window, to recompute them on a shorter window


def scenario_for(claim: Claim, laws: Mapping[str, str], seed_offset: int):
    """The claim's scenario with its variation tables merged in, the laws set and the seed moved on."""
    from formation_mj.scenario.schema import parse_scenario, parse_toml, set_controllers

    path = scenario_dir() / claim.scenario
    text = path.read_text()
    data = merge_tables(parse_toml(text, str(path)), claim.vary)
    set_controllers(data, dict(laws))
    data["seed"] = int(data.get("seed", 0)) + seed_offset
    try:
        return parse_scenario(data, name=path.stem, source=str(path), text=text)
    except ScenarioError as exc:
        raise ScenarioError(f"{claim.id}: {exc.message} (with the claim's `vary`)", exc.key, str(path)) from None


Job = tuple[Claim, Mapping[str, str], str, int]  # claim, laws, plant, seed offset
WORLDS = 16  # runs stepped side by side in one loop (`runner.run_worlds`)


def _run_jobs(jobs: Sequence[Job], duration: float | None) -> list[Run]:
    """Runs of one plant as the worlds of one loop; each is the run alone, bit for bit."""
    from formation_mj.runner import run_worlds

    results = run_worlds([scenario_for(claim, laws, k) for claim, laws, _, k in jobs], plant=jobs[0][2],
                         duration=duration)
    return [Run(res.ok, res.reason, res.trajectory, res.metrics, res.scenario.metrics_from) for res in results]


class Runner:
    """Runs each (scenario, laws, plant, duration, variation, seed) once, however many claims use it;
    `prefetch` computes a set of them in `jobs` worker processes first."""

    def __init__(self, quick: bool, progress: Callable[[str], None] | None = None, jobs: int = 1):
        self.quick, self.progress, self.jobs = quick, progress, jobs
        self.cache: dict[tuple, Run] = {}

    scenario = staticmethod(scenario_for)

    def key(self, claim: Claim, laws: Mapping[str, str], plant: str, seed_offset: int) -> tuple:
        return (claim.scenario, tuple(sorted(laws.items())), plant, self.duration(claim),
                repr(sorted(claim.vary.items())), seed_offset)

    def duration(self, claim: Claim) -> float | None:
        return claim.quick_duration if self.quick else None

    def _say(self, claim: Claim, laws: Mapping[str, str], plant: str, seed_offset: int) -> None:
        if self.progress:
            d = self.duration(claim)
            self.progress(f"{claim.scenario} {dict(laws)} {plant} seed+{seed_offset}" + (f" {d:g} s" if d else ""))

    def prefetch(self, jobs: Sequence[Job]) -> None:
        """Run what `jobs` need and the cache lacks: chunks of runs of one plant and duration as
        batched worlds, the chunks spread over `jobs` worker processes."""
        todo: dict[tuple, Job] = {}
        for job in jobs:
            todo.setdefault(self.key(*job), job)
        todo = {k: j for k, j in todo.items() if k not in self.cache}
        chunks = self._chunks(list(todo.items()))
        for claim, laws, plant, k in todo.values():
            self._say(claim, laws, plant, k)
        if self.jobs <= 1 or len(chunks) <= 1:
            for chunk in chunks:
                self._store(chunk, _run_jobs([j for _, j in chunk], self.duration(chunk[0][1][0])))
            return
        from concurrent.futures import ProcessPoolExecutor
        from multiprocessing import get_context

        with ProcessPoolExecutor(max_workers=self.jobs, mp_context=get_context("spawn")) as pool:
            futures = [(chunk, pool.submit(_run_jobs, [j for _, j in chunk], self.duration(chunk[0][1][0])))
                       for chunk in chunks]
            for chunk, future in futures:
                self._store(chunk, future.result())

    def _chunks(self, items: list[tuple[tuple, Job]]) -> list[list[tuple[tuple, Job]]]:
        """Runs of one plant and duration, at most `WORLDS` a chunk and small enough that every
        worker gets one."""
        groups: dict[tuple, list[tuple[tuple, Job]]] = {}
        for key, job in items:
            groups.setdefault((job[2], self.duration(job[0])), []).append((key, job))
        size = max(1, min(WORLDS, -(-len(items) // max(1, self.jobs))))
        return [g[i:i + size] for g in groups.values() for i in range(0, len(g), size)]

    def _store(self, chunk: Sequence[tuple[tuple, Job]], runs: Sequence[Run]) -> None:
        for (key, _), run in zip(chunk, runs, strict=True):
            self.cache[key] = run

    def __call__(self, claim: Claim, laws: Mapping[str, str], plant: str, seed_offset: int) -> Run:
        key = self.key(claim, laws, plant, seed_offset)
        if key not in self.cache:
            self._say(claim, laws, plant, seed_offset)
            self.cache[key] = _run_jobs([(claim, laws, plant, seed_offset)], self.duration(claim))[0]
        return self.cache[key]


@dataclass
class Verdict:
    claim: Claim
    plant: str
    verdict: str
    expected: str | None
    detail: str = ""
    means: list[float] = field(default_factory=list)  # per law set: mean over seeds of the worst robot's value
    intervals: list[tuple[float, float]] = field(default_factory=list)  # per law set: its 95 % t interval
    worst: str = ""  # the robot most often worst, for the claimed law
    contacts: str = "-"
    flips: list[str] = field(default_factory=list)
    reason: str = ""

    @property
    def matches(self) -> bool:
        return self.expected is None or self.expected == self.verdict


def robots_of(claim: Claim, run: Run) -> list[str]:
    """The robots a claim's selector covers in this run."""
    names = [str(n) for n in run.trajectory["robot_names"]]
    roles = [run.metrics["robots"][n]["role"] for n in names]
    return [names[i] for i in select(claim.robots, names, roles)]


def _worst(test: str, values: Sequence[float]) -> int:
    """Index of the worst robot's value for the test (nan first: it fails)."""
    x = np.asarray(values, float)
    if np.any(np.isnan(x)):
        return int(np.argmax(np.isnan(x)))
    if test == "above":
        return int(np.argmin(x))
    if test == "within":
        return int(np.argmax(np.abs(x - 1.0)))
    return int(np.argmax(x))  # below, less_than: lower is better


def seed_values(claim: Claim, runs: Sequence[Run], args: Mapping[str, Any]) -> tuple[list[float], list[str]]:
    """Per seed: the worst covered robot's value and its name (nan for a failed run).

    Raises:
        NotApplicable: the plant of these runs cannot produce the measure.
    """
    fn = MEASURES[claim.measure].fn
    values, worst = [], []
    for run in runs:
        if not run.ok:
            values.append(float("nan"))
            worst.append("")
            continue
        robots = robots_of(claim, run)
        per_robot = [float(fn(run.trajectory, run.metrics, r, **args)) for r in robots]
        k = _worst(claim.test, per_robot)
        values.append(per_robot[k])
        worst.append(robots[k])
    return values, worst


@dataclass(frozen=True)
class Contacts:
    touched: int  # seeds with any contact in the window
    seeds: int
    robot_steps: int
    obstacle_steps: int
    first_t: float | None

    def __str__(self) -> str:
        if not self.touched:
            return f"none (0/{self.seeds})"
        return (f"{self.touched}/{self.seeds} seeds: robot-robot {self.robot_steps}, obstacle {self.obstacle_steps} "
                f"steps, from {self.first_t:.2f} s")


def contacts_in_window(runs: Sequence[Run], start: float, end: float = np.inf) -> Contacts:
    """Chassis contacts at control instants start <= t <= end, over the seeds' runs (per-sample
    counts of touching pairs, `robot_contacts` and `obstacle_contacts`, on both plants)."""
    touched = robot = obstacle = 0
    first: float | None = None
    for run in runs:
        traj = run.trajectory
        if "t" not in traj:
            continue
        w = (traj["t"] >= start) & (traj["t"] <= end + 1e-9)
        rc = np.asarray(traj.get("robot_contacts", np.zeros(len(w))))[w] > 0
        oc = np.asarray(traj.get("obstacle_contacts", np.zeros(len(w))))[w] > 0
        robot, obstacle = robot + int(rc.sum()), obstacle + int(oc.sum())
        if rc.any() or oc.any():
            touched += 1
            t0 = float(traj["t"][w][np.argmax(rc | oc)])
            first = t0 if first is None else min(first, t0)
    return Contacts(touched, len(runs), robot, obstacle, first)


def check_seeds_vary(claim: Claim, per_law_runs: Sequence[Sequence[Run]]) -> None:
    """A comparison over seeds that all give the same trajectory would report a zero-width
    interval; that is a claims-file error.

    Raises:
        ScenarioError: some law's seeds give bit-identical trajectories.
    """
    for laws, runs in zip((claim.controllers, *claim.against), per_law_runs, strict=True):
        poses = [r.trajectory["pose"] for r in runs if r.ok]
        if len(poses) > 1 and all(np.array_equal(poses[0], p, equal_nan=True) for p in poses[1:]):
            raise ScenarioError(
                f"{claim.id}: the {len(poses)} seeds of {dict(laws) or 'the scenario laws'} give identical trajectories; "
                "expected a random element in `vary` (start_jitter, sensors, ...)", f"claims[{claim.index}].vary")


def _verdict(claim: Claim, per_law: Sequence[Sequence[float]], threshold: float, contacts: Contacts,
             margin: float | None = None) -> tuple[str, str, bool]:
    """(verdict, detail, whether the test could reach alpha with these seeds)."""
    d = decide(claim.test, threshold, per_law, paired=claim.paired, method=claim.method,
               margin=claim.margin.value if margin is None else margin)
    if d.verdict == HOLDS and contacts.touched:
        return FAILS, f"{d.detail}; would hold, but robots touched in the window ({contacts})", True
    return d.verdict, d.detail, d.reachable


def cut_runs(claim: Claim, per_law_runs: Sequence[Sequence[Run]], end: float) -> list[list[Run]]:
    """The runs as if they had ended at `end` (those that end earlier as they are)."""
    metric = claim.measure == "metric"
    return [[Run(r.ok, r.reason, *truncated(r.trajectory, r.metrics, r.metrics_from, end, with_metrics=metric),
                 r.metrics_from) if r.ok and float(r.trajectory["t"][-1]) > end else r for r in runs]
            for runs in per_law_runs]


def _at_window(claim: Claim, per_law_runs: Sequence[Sequence[Run]], start: float | None, end: float | None) -> str:
    """The verdict with the window moved: its start argument set to `start`, the runs cut at `end`."""
    name = MEASURES[claim.measure].window
    args = {**claim.args, name: start} if name and start is not None else claim.args
    if end is not None:
        per_law_runs = cut_runs(claim, per_law_runs, end)
    try:
        values = [seed_values(claim, runs, args)[0] for runs in per_law_runs]
    except EmptyWindow:
        return INCONCLUSIVE
    return _verdict(claim, values, claim.threshold, contacts_in_window(per_law_runs[0], window_start(claim, args)))[0]


def _flips(claim: Claim, per_law_runs: Sequence[Sequence[Run]], per_law: Sequence[Sequence[float]],
           contacts: Contacts) -> list[str]:
    """For each project threshold, margin or window: the nearest values at which the verdict changes.
    Windows are varied for every measure: the start argument where the measure has one, and the end
    (the runs cut short) for all, `metric` measures included."""
    out = []
    if claim.source.kind == "project":
        found = nearest_flips(lambda x: _verdict(claim, per_law, x, contacts)[0], claim.threshold,
                              threshold_candidates(claim.threshold))
        out.append("threshold " + ("; ".join(f"{x:.4g} -> {v}" for x, v in found) or "no flip within x1000"))
    if claim.test == "less_than" and claim.margin.kind == "project" and claim.margin.value > 0:
        found = nearest_flips(lambda x: _verdict(claim, per_law, claim.threshold, contacts, x)[0], claim.margin.value,
                              threshold_candidates(claim.margin.value))
        out.append("margin " + ("; ".join(f"{x:.4g} -> {v}" for x, v in found) or "no flip within x1000"))
    if claim.window.kind != "project":
        return out
    runs0 = [r for r in per_law_runs[0] if r.ok]
    end = min(float(r.trajectory["t"][-1]) for r in runs0) if runs0 else 0.0
    start = window_start(claim, claim.args)
    name = MEASURES[claim.measure].window
    if name:
        found = nearest_flips(lambda x: _at_window(claim, per_law_runs, x, None), start,
                              list(np.linspace(0.0, 0.9 * end, 19)), refine=8)
        out.append(f"window `{name}` " + ("; ".join(f"{x:.3g} s -> {v}" for x, v in found) or "no flip in the run"))
    rms_metric = claim.measure == "metric" and "rms" in str(claim.args.get("key", ""))
    lower = max(start, min((r.metrics_from for r in runs0), default=0.0)) if rms_metric else start
    found = nearest_flips(lambda x: _at_window(claim, per_law_runs, None, x), end,
                          list(np.linspace(lower + 0.1 * (end - lower), end, 10)[:-1]), refine=8)
    out.append("window end " + ("; ".join(f"{x:.3g} s -> {v}" for x, v in found) or f"no flip from {lower:.3g} s on")
               + f" (the window ends at {end:.3g} s; a longer one is not measured)")
    return out


def refused_on(claim: Claim, plant: str) -> str | None:
    """Why `plant` cannot run the claim's scenario (an option of it or of `vary` that the plant's
    model lacks: sim/perturb.py), or None."""
    found = scenario_for(claim, claim.controllers, 0).options.refused_on(plant)
    return None if found is None else f"the {plant} plant cannot apply `{found[0]}` ({found[1]} in its model)"


def evaluate_one(claim: Claim, plant: str, runner: Runner, quick: bool) -> Verdict:
    """Run one claim on one plant over its seeds and decide."""
    expected = (claim.expected_quick if quick else claim.expected).get(plant)
    n = claim.quick_seeds if quick else claim.seeds
    if cannot := plant_cannot(claim.measure, claim.args, plant):
        return Verdict(claim, plant, NOT_APPLICABLE, expected, cannot)
    if quick and claim.quick_duration is not None and (gap := window_gap(claim, claim.quick_duration)):
        return Verdict(claim, plant, UNDECIDABLE, expected, f"not run: {gap}")
    law_sets = (claim.controllers, *claim.against)
    per_law_runs = [[runner(claim, laws, plant, k) for k in range(n)] for laws in law_sets]
    if claim.window.end_s is not None:  # the sentence's window ends there: what follows is not judged
        per_law_runs = cut_runs(claim, per_law_runs, claim.window.end_s)
    failed = next((f"run with {dict(laws)} failed: {r.reason}" for laws, runs in zip(law_sets, per_law_runs, strict=True)
                   for r in runs if not r.ok), "")
    contacts = contacts_in_window(per_law_runs[0], window_start(claim, claim.args))
    try:
        evaluated = [seed_values(claim, runs, claim.args) for runs in per_law_runs]
    except NotApplicable as exc:
        return Verdict(claim, plant, NOT_APPLICABLE, expected, str(exc), contacts=str(contacts))
    except EmptyWindow as exc:
        if quick:
            return Verdict(claim, plant, UNDECIDABLE, expected, str(exc), contacts=str(contacts))
        raise ScenarioError(f"{claim.id}: {exc}", f"claims[{claim.index}].args") from None
    if claim.test == "less_than":
        check_seeds_vary(claim, per_law_runs)
    per_law = [v for v, _ in evaluated]
    verdict, detail, reachable = _verdict(claim, per_law, claim.threshold, contacts)
    if quick and not reachable:
        verdict, detail = UNDECIDABLE, f"{detail}; {n} quick seeds cannot decide"
    if plant in claim.by_construction:
        verdict, detail = BY_CONSTRUCTION, f"{detail}; would be {verdict}, but {claim.by_construction[plant]}"
    worst = Counter(w for w in evaluated[0][1] if w).most_common(1)
    return Verdict(claim, plant, verdict, expected, detail, means=[float(np.mean(v)) for v in per_law],
                   intervals=[_interval(v) for v in per_law], worst=worst[0][0] if worst else "",
                   contacts=str(contacts), flips=_flips(claim, per_law_runs, per_law, contacts), reason=failed)


def _interval(values: Sequence[float]) -> tuple[float, float]:
    _, _, lo, hi = t_interval(values, LEVEL)
    return lo, hi


def evaluate(claims: list[Claim], *, quick: bool, plants: tuple[str, ...] = PLANTS,
             progress: Callable[[str], None] | None = None, jobs: int = 1,
             decided: Callable[[list[Verdict]], None] | None = None) -> list[Verdict]:
    """Every claim on every plant, scenario by scenario (the runs of one scenario are computed
    together, in `jobs` processes, and dropped once no later claim needs them). `decided` is
    called with the verdicts so far after each claim (a long audit reports as it goes)."""
    runner = Runner(quick, progress, jobs)
    out = []
    for i, claim in enumerate(claims):
        if i == 0 or claims[i - 1].scenario != claim.scenario:
            group = [c for c in claims[i:] if c.scenario == claim.scenario
                     and not (quick and c.quick_duration is not None and window_gap(c, c.quick_duration))]
            runner.prefetch([(c, laws, plant, k) for c in group for plant in plants if refused_on(c, plant) is None
                             for laws in (c.controllers, *c.against) for k in range(c.quick_seeds if quick else c.seeds)])
        for plant in plants:
            refused = refused_on(claim, plant)
            out.append(evaluate_one(claim, plant, runner, quick) if refused is None else Verdict(
                claim, plant, NOT_APPLICABLE, (claim.expected_quick if quick else claim.expected).get(plant), refused))
        if decided is not None:
            decided(out)
        if all(c.scenario != claim.scenario for c in claims[i + 1:]):
            runner.cache.clear()  # no later claim reuses these runs: free their trajectories
    return out


def _fmt(values: Sequence[float], intervals: Sequence[tuple[float, float]] = ()) -> str:
    """Each law's seed mean, with its 95 % interval where there is one."""
    parts = []
    for k, v in enumerate(values):
        lo, hi = intervals[k] if k < len(intervals) else (float("nan"), float("nan"))
        parts.append(f"{v:.4g} [{lo:.4g}, {hi:.4g}]" if np.isfinite(lo) else f"{v:.4g}")
    return " vs ".join(parts) or "-"


def _test_text(c: Claim) -> str:
    return {"below": f"< {c.threshold:g}", "above": f"> {c.threshold:g}", "within": f"within {c.threshold:.0%} of 1",
            "less_than": f"first < {c.threshold:g} x others by more than {c.margin.value:g} ({c.paired}, {c.method})"}[c.test]


def _source_text(s: Source) -> str:
    return f"{s.kind}: {s.basis}"


def report(verdicts: list[Verdict], *, quick: bool) -> str:
    lines = [
        "# Paper-claims audit",
        "",
        f"Mode: {'quick (shortened durations and seeds, as in CI)' if quick else 'full-length runs'}. Each claim runs "
        "over its seeds; values are means over the seeds of the worst covered robot's value, with their 95 % t "
        "interval; verdicts at alpha = 0.05 "
        "(docs/audit.md). Contacts: seeds of the claimed law with chassis contact in the claim's window.",
        "",
        "| claim | plant | seeds | mean value(s) | worst robot | test | statistic | contacts | verdict | expected | |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for v in verdicts:
        c = v.claim
        flag = "" if v.matches else "**changed**"
        n = c.quick_seeds if quick else c.seeds
        lines.append(f"| {c.id} | {v.plant} | {n} | {_fmt(v.means, v.intervals)} | {v.worst or '-'} | {_test_text(c)} | "
                     f"{v.detail} | {v.contacts} | {v.verdict} | {v.expected or '-'} | {flag} |")
    lines += ["", "## Claims", ""]
    seen = set()
    for v in verdicts:
        c = v.claim
        if c.id in seen:
            continue
        seen.add(c.id)
        laws = ", ".join(f"{k}={val}" for k, val in c.controllers.items()) or "the scenario's laws"
        against = " | ".join(", ".join(f"{k}={val}" for k, val in a.items()) for a in c.against)
        others = f"; against {against}" if c.against else ""
        vary = "; ".join(f"[{k}] {dict(t)}" for k, t in c.vary.items()) or "nothing"
        lines += [f"- **{c.id}** — {c.text} (`{c.scenario}`, {laws}{others}; measure `{c.measure}` "
                  f"{dict(c.args) if c.args else ''} of {', '.join(c.robots)}, worst robot).",
                  f"  - Threshold: {_source_text(c.source)}",
                  f"  - Window: {_source_text(c.window)}" + (f" (ends at {c.window.end_s:g} s)"
                                                               if c.window.end_s else ""),
                  f"  - Seeds vary by: {vary}"]
        if c.test == "less_than":
            lines.append(f"  - Margin {c.margin.value:g}: {_source_text(c.margin)}")
        for plant, why in c.by_construction.items():
            lines.append(f"  - **{plant}: true by construction:** {why}")
        for w in verdicts:
            if w.claim.id != c.id:
                continue
            flips = f" Flips: {'; '.join(w.flips)}." if w.flips else ""
            cause = f" Run failure: {w.reason}." if w.reason else ""
            why = f" {c.why[w.plant]}" if w.plant in c.why and w.verdict in (FAILS, INCONCLUSIVE) else ""
            lines.append(f"  - {w.plant}: {w.verdict} ({w.detail}).{flips}{cause}{why}")
    return "\n".join(lines) + "\n"


def run_audit(args: Any) -> int:
    if args.jobs < 1:
        raise ScenarioError(f"expected at least 1 worker, got {args.jobs}", "--jobs")
    claims = load_claims(args.claims)
    if args.only:
        unknown = sorted(set(args.only) - {c.id for c in claims})
        if unknown:
            raise ScenarioError(f"no claim {', '.join(unknown)} in {args.claims}: expected one of "
                                f"{', '.join(c.id for c in claims)}", "--only")
        claims = [c for c in claims if c.id in args.only]
    out = Path(args.out)

    def decided(so_far: list[Verdict]) -> None:
        atomic_write_text(out / "audit.md", report(so_far, quick=args.quick))
        for v in so_far[-len(plants):]:
            changed = "" if v.matches else "   <- changed"
            print(f"{v.claim.id:8s} {v.plant:8s} {v.verdict:14s} {_fmt(v.means, v.intervals)}{changed}",
                  flush=True)

    plants = tuple(args.plant or PLANTS)
    try:
        verdicts = evaluate(claims, quick=args.quick, plants=plants, jobs=args.jobs, decided=decided,
                            progress=None if args.quiet else lambda s: print(f"  running {s}", file=sys.stderr, flush=True))
    except ScenarioError as exc:
        raise (exc if exc.file else exc.with_file(str(args.claims))) from None
    atomic_write_text(out / "audit.md", report(verdicts, quick=args.quick))
    changed = [v for v in verdicts if not v.matches]
    print(f"wrote {out / 'audit.md'}: {len(verdicts)} verdicts, {len(changed)} differ from the stored expectation")
    return 1 if changed else 0
