"""The paper-claims audit: does each seed's checkable claim hold on the nominal plant and in MuJoCo?

`scenarios/claims.toml` lists the claims (control-laws note §8): each names a scenario, the
laws, a measure computed from the run's trajectory, a test (`below`, `above`, `within`, or a
comparison `less_than` between laws) with a threshold taken from the note, and the verdict last
measured on each plant, for the full-length runs (`expected`) and for the shortened CI runs
(`expected_quick`). `formation-mj audit` runs them all and writes `audit.md`; it exits 1 when a
verdict differs from its expectation. A claim that fails under physics is a finding, not a bug.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from formation_mj.metrics import decay_rate, lumped_disturbance, rms, total_variation_per_s
from formation_mj.progress import progress as make_progress
from formation_mj.record.files import atomic_write_text
from formation_mj.scenario.errors import ScenarioError
from formation_mj.scenario.fields import check_keys, get_float, get_str, require_table

PLANTS = ("nominal", "mujoco")
VERDICTS = ("holds", "does not hold")
SCENARIO_DIR = Path(__file__).resolve().parents[1] / "scenarios"

Measure = Callable[..., float]
MEASURES: dict[str, tuple[Measure, str]] = {}


def measure(name: str, doc: str) -> Callable[[Measure], Measure]:
    def add(fn: Measure) -> Measure:
        MEASURES[name] = (fn, doc)
        return fn

    return add


def _index(traj: Mapping[str, np.ndarray], robot: str) -> int:
    names = [str(n) for n in traj["robot_names"]]
    if robot not in names:
        raise KeyError(f"no robot {robot!r} in the run (robots: {', '.join(names)})")
    return names.index(robot)


@measure("metric", "a value of metrics.json's robots.<robot> (args: key)")
def _metric(traj, metrics, robot, key):
    value = metrics["robots"][robot][key] if robot else metrics["formation"][key]
    return float("nan") if value is None else float(value)


@measure("reaching_time_ratio", "time for |s| to reach 1e-3 and stay, over |s(0)|/f (args: signal, gain)")
def _reaching_ratio(traj, metrics, robot, signal, gain):
    s = np.abs(traj[f"diag/{robot}/{signal}"])
    t = traj["t"]
    outside = np.nonzero(~(s < 1e-3))[0]
    if outside.size == 0 or outside[-1] == len(s) - 1:
        return float("nan") if outside.size else 0.0
    return float(t[outside[-1] + 1] / (s[0] / gain))


@measure("first_time_below", "first time every listed signal is below a bound (args: signals, bound)")
def _first_below(traj, metrics, robot, signals, bound):
    s = np.max(np.abs(np.stack([traj[f"diag/{robot}/{name}"] for name in signals])), axis=0)
    hit = np.nonzero(s < bound)[0]
    return float(traj["t"][hit[0]]) if hit.size else float("inf")


@measure("command_tv_per_s", "total variation per second of the law's command channels, summed (args: channels)")
def _command_tv(traj, metrics, robot, channels=(0, 1), start=0.0):
    i, t = _index(traj, robot), traj["t"]
    w = t >= start
    return float(sum(total_variation_per_s(t[w], traj["command"][w, i, c]) for c in channels))


@measure("peak_abs_command", "peak |command channel| after `start` (args: channel, start)")
def _peak_command(traj, metrics, robot, channel, start=0.0):
    i = _index(traj, robot)
    return float(np.nanmax(np.abs(traj["command"][traj["t"] >= start, i, channel])))


@measure("decay_rate_over_gain", "fitted exponential decay rate of the distance error over a gain (args: gain)")
def _decay_ratio(traj, metrics, robot, gain):
    i = _index(traj, robot)
    return decay_rate(traj["t"], traj["distance_error"][:, i]) / gain


@measure("max_distance_error_moving", "max |l - l_d| while the leader's reference speed exceeds `v_min` (args: v_min, start)")
def _max_error_moving(traj, metrics, robot, v_min=0.02, start=0.0):
    i, t = _index(traj, robot), traj["t"]
    ref = traj["reference"][:, :2]
    speed = np.zeros(len(t))
    speed[1:] = np.linalg.norm(np.diff(ref, axis=0), axis=1) / np.diff(t)
    window = (t >= start) & (speed > v_min)
    return float(np.nanmax(np.abs(traj["distance_error"][window, i])))


@measure("rms_position_error_after", "RMS of the position error after `start` (args: start)")
def _rms_after(traj, metrics, robot, start):
    i = _index(traj, robot)
    return rms(traj["position_error"][traj["t"] >= start, i])


@measure("ndob_estimate_error_max", "max |d_hat - d| after `start`, d the lumped disturbance T'' - G u (args: start)")
def _ndob_error(traj, metrics, robot, start):
    i = _index(traj, robot)
    d = lumped_disturbance(traj, i)
    d_hat = np.column_stack([traj[f"diag/{robot}/dhat1"], traj[f"diag/{robot}/dhat2"]])
    w = traj["t"] >= start
    return float(np.nanmax(np.abs(d_hat - d)[w]))


@measure("max_abs_signal", "max |diag signal| over the run (args: signal)")
def _max_signal(traj, metrics, robot, signal):
    return float(np.nanmax(np.abs(traj[f"diag/{robot}/{signal}"])))


@dataclass(frozen=True)
class Claim:
    id: str
    text: str
    scenario: str
    measure: str
    robot: str
    args: Mapping[str, Any]
    test: str  # below | above | within | less_than
    threshold: float
    controllers: Mapping[str, str] = field(default_factory=dict)
    against: tuple[Mapping[str, str], ...] = ()  # other law sets, for less_than
    quick_duration: float | None = None
    expected: Mapping[str, str] = field(default_factory=dict)
    expected_quick: Mapping[str, str] = field(default_factory=dict)
    why: str = ""


def load_claims(path: str | Path) -> list[Claim]:
    from formation_mj.scenario.schema import parse_toml

    p = Path(path)
    try:
        text = p.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"cannot read the claims: {exc}", file=str(p)) from None
    data = parse_toml(text, str(p))
    claims = []
    for i, c in enumerate(data.get("claims", [])):
        path_ = f"claims[{i}]"
        c = require_table(c, path_)
        check_keys(c, ["id", "text", "scenario", "measure", "robot", "args", "test", "threshold", "controllers",
                       "against", "quick_duration_s", "expected", "expected_quick", "why"], path_)
        name = get_str(c, "measure", path_, choices=tuple(MEASURES))
        test = get_str(c, "test", path_, choices=("below", "above", "within", "less_than"))
        for key in ("expected", "expected_quick"):
            for plant, verdict in require_table(c.get(key, {}), f"{path_}.{key}").items():
                if plant not in PLANTS or verdict not in VERDICTS:
                    raise ScenarioError(f"expected plant in {PLANTS} and verdict in {VERDICTS}", f"{path_}.{key}.{plant}",
                                        str(p))
        claims.append(Claim(
            id=get_str(c, "id", path_), text=get_str(c, "text", path_), scenario=get_str(c, "scenario", path_),
            measure=name, robot=get_str(c, "robot", path_, ""), args=dict(c.get("args", {})), test=test,
            threshold=get_float(c, "threshold", path_), controllers=dict(c.get("controllers", {})),
            against=tuple(dict(a) for a in c.get("against", [])),
            quick_duration=get_float(c, "quick_duration_s", path_, None, positive=True),
            expected=dict(c.get("expected", {})), expected_quick=dict(c.get("expected_quick", {})),
            why=get_str(c, "why", path_, ""),
        ))
    return claims


@dataclass
class Verdict:
    claim: Claim
    plant: str
    values: list[float]
    verdict: str
    expected: str | None
    reason: str = ""

    @property
    def matches(self) -> bool:
        return self.expected is None or self.expected == self.verdict


def _decide(claim: Claim, values: list[float]) -> str:
    v = values[0]
    if not all(math.isfinite(x) for x in values):
        return "does not hold"
    if claim.test == "below":
        ok = v < claim.threshold
    elif claim.test == "above":
        ok = v > claim.threshold
    elif claim.test == "within":
        ok = abs(v - 1.0) <= claim.threshold
    else:  # less_than: the claimed law's value below `threshold` x every other law's
        ok = all(v < claim.threshold * other for other in values[1:])
    return "holds" if ok else "does not hold"


class Runner:
    """Runs each (scenario, laws, plant, duration) once, however many claims use it."""

    def __init__(self, quick: bool, progress: Callable[[str], None] | None = None):
        self.quick, self.cache, self.progress = quick, {}, progress

    def __call__(self, claim: Claim, laws: Mapping[str, str], plant: str):
        from formation_mj.runner import run
        from formation_mj.scenario.schema import load_scenario

        duration = claim.quick_duration if self.quick else None
        key = (claim.scenario, tuple(sorted(laws.items())), plant, duration)
        if key not in self.cache:
            sc = load_scenario(SCENARIO_DIR / claim.scenario, controllers=dict(laws))  # bad input: before any output
            if self.progress:
                self.progress(f"{claim.scenario} {dict(laws)} {plant}" + (f" {duration:g} s" if duration else ""))
            bar = make_progress(duration or sc.duration, "sim-s", f"{sc.name} {plant}") if self.progress else None
            try:
                self.cache[key] = run(sc, plant=plant, duration=duration, progress=bar.update_to if bar else None)
            finally:
                if bar:
                    bar.close()
        return self.cache[key]


def evaluate(claims: list[Claim], *, quick: bool, plants: tuple[str, ...] = PLANTS,
             progress: Callable[[str], None] | None = None) -> list[Verdict]:
    runner = Runner(quick, progress)
    out = []
    fn_of = {name: fn for name, (fn, _) in MEASURES.items()}
    for claim in claims:
        for plant in plants:
            expected = (claim.expected_quick if quick else claim.expected).get(plant)
            values, reason = [], ""
            for laws in (claim.controllers, *claim.against):
                res = runner(claim, laws, plant)
                if not res.ok:
                    reason = f"run with {dict(laws)} failed: {res.reason}"
                    values.append(float("nan"))
                    continue
                values.append(float(fn_of[claim.measure](res.trajectory, res.metrics, claim.robot, **claim.args)))
            out.append(Verdict(claim, plant, values, _decide(claim, values), expected, reason))
    return out


def _fmt(values: list[float]) -> str:
    return " vs ".join(f"{v:.4g}" for v in values)


def report(verdicts: list[Verdict], *, quick: bool) -> str:
    lines = [
        "# Paper-claims audit",
        "",
        f"Mode: {'quick (shortened durations, as in CI)' if quick else 'full-length runs'}. "
        "Thresholds come from the control-laws note §8, not from these results.",
        "",
        "| claim | plant | value(s) | test | verdict | expected | |",
        "|---|---|---|---|---|---|---|",
    ]
    for v in verdicts:
        c = v.claim
        test = {"below": f"< {c.threshold:g}", "above": f"> {c.threshold:g}", "within": f"within {c.threshold:.0%} of 1",
                "less_than": f"first < {c.threshold:g} x others"}[c.test]
        flag = "" if v.matches else "**changed**"
        lines.append(f"| {c.id} | {v.plant} | {_fmt(v.values)} | {test} | {v.verdict} | {v.expected or '-'} | {flag} |")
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
        lines.append(f"- **{c.id}** — {c.text} (`{c.scenario}`, {laws}{others}; measure `{c.measure}` "
                     f"{dict(c.args) if c.args else ''} of {c.robot or 'the formation'}).")
        for w in verdicts:
            if w.claim.id == c.id and w.verdict == "does not hold":
                cause = f" Run failure: {w.reason}." if w.reason else ""
                lines.append(f"  - {w.plant}: does not hold ({_fmt(w.values)}).{cause} {c.why}".rstrip())
    return "\n".join(lines) + "\n"


def run_audit(args: Any) -> int:
    claims = load_claims(args.claims)
    if args.only:
        claims = [c for c in claims if c.id in args.only]
    quiet = getattr(args, "quiet", False)
    verdicts = evaluate(claims, quick=args.quick, plants=tuple(args.plant or PLANTS),
                        progress=None if quiet else lambda s: print(f"  running {s}", file=sys.stderr, flush=True))
    out = Path(args.out)
    atomic_write_text(out / "audit.md", report(verdicts, quick=args.quick))
    changed = [v for v in verdicts if not v.matches]
    for v in verdicts:
        print(f"{v.claim.id:8s} {v.plant:8s} {v.verdict:14s} {_fmt(v.values)}" + ("   <- changed" if not v.matches else ""))
    print(f"wrote {out / 'audit.md'}: {len(verdicts)} verdicts, {len(changed)} differ from the stored expectation")
    return 1 if changed else 0
