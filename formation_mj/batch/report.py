"""Readable summaries of a batch: results.md (mean ± std over seeds of every metric, per scenario
and compared variant), the figures of each scenario, and report.md linking them. Deterministic:
no wall times, no dates, so two identical batches write identical files."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from formation_mj.batch import figures, spread
from formation_mj.batch.execute import BatchResult
from formation_mj.batch.plan import Plan
from formation_mj.batch.results import HEAD, PARAM_PREFIX, TAIL, ResultStore, cell
from formation_mj.batch.specs import RunSpec
from formation_mj.paths import safe_join
from formation_mj.record.files import atomic_write_text, read_npz
from formation_mj.stats import t_interval

NOT_STATS = {"status", "reason", "collision", "expected_contact"}


@dataclass
class VariantRuns:
    """The runs of one scenario file and one compared variant (laws and parameter values), all seeds."""

    scenario_file: str
    scenario: str
    label: str
    specs: list[RunSpec]
    rows: list[dict[str, Any]]


def variant_label(spec: RunSpec, plan: Plan) -> str:
    """Legend / column label of a spec's variant: the laws (when compared) and swept values."""
    parts = []
    if plan.varies_controllers or not plan.params:
        parts.append(f"{spec.leader_controller or '-'} / {spec.follower_controller or '-'}")
    parts += [f"{k}={cell(v)}" for k, v in spec.overrides]
    return ", ".join(parts)


def group_runs(plan: Plan, result: BatchResult) -> list[VariantRuns]:
    """Groups in matrix order; rows of finished runs only."""
    rows = {r["row"]["run_id"]: r["row"] for r in result.records}
    groups: dict[tuple[str, str], VariantRuns] = {}
    for spec in plan.specs:
        label = variant_label(spec, plan)
        g = groups.setdefault((spec.scenario_file, label), VariantRuns(spec.scenario_file, spec.scenario, label, [], []))
        g.specs.append(spec)
        if spec.run_id in rows:
            g.rows.append(rows[spec.run_id])
    return list(groups.values())


def _stat(key: str, values: Sequence[Any]) -> str:
    """mean ± sd of the finite values, with how many of the runs have one beside it (always for a
    settling time, `2/3 settled`; for another metric where some run has none)."""
    x = np.array([v for v in values if isinstance(v, int | float) and not isinstance(v, bool) and v is not None
                  and math.isfinite(v)], float)
    count = spread.count_text(key, x.size, len(values))
    note = f" ({count})" if x.size < len(values) or key.endswith("settling_time_s") else ""
    if x.size == 0:
        return f"–{note}"
    if x.size == 1:
        return f"{x[0]:.4g}{note}"
    return f"{np.mean(x):.4g} ± {np.std(x, ddof=1):.2g}{note}"


def _collision_cell(rows: Sequence[Mapping[str, Any]]) -> str:
    """Runs whose robots touched, of the ok runs ("expected" when the scenario declares the contact)."""
    ok = [r for r in rows if r["status"] == "ok"]
    touched = sum(bool(r.get("collision")) for r in ok)
    expected = touched and all(r.get("expected_contact") for r in ok if r.get("collision"))
    return f"**{touched}/{len(ok)}**" + (" (expected)" if expected else "") if touched else f"0/{len(ok)}"


def contact_lines(result: BatchResult, out: Path) -> list[str]:
    """report.md's contact section: every run whose robots touched, with the pairs and times."""
    from formation_mj.safety import contact_line

    lines = []
    for r in result.records:
        row = r["row"]
        if not row.get("collision"):
            continue
        try:
            metrics = json.loads((out / "runs" / row["run_id"] / "metrics.json").read_text())
        except (OSError, ValueError):
            metrics = {}
        lines.append(f"- `{row['run_id']}`: " + (contact_line(metrics) or "COLLISION (metrics.json unreadable)"))
    if not lines:
        return ["No robot touched another robot, an obstacle or a wall in any run.", ""]
    return ["## Contacts", "", f"{len(lines)} of {len(result.records)} runs had chassis contact:", "", *lines, ""]


def _metric_keys(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    skip = set(HEAD) | set(TAIL) | NOT_STATS
    return list(dict.fromkeys(k for r in rows for k in r if k not in skip and not k.startswith(PARAM_PREFIX)))


# The headline quantities of a run, each the worst robot's value: (label, metric suffix, pick).
HEADLINE = (
    ("worst follower position error RMS [m]", ".position_error_rms_m", max),
    ("worst follower position error final [m]", ".position_error_final_m", max),
    ("leader tracking error RMS [m]", ".tracking_error_rms_m", max),
    ("max motor saturation fraction", ".motor_saturation_fraction", max),
    ("max input saturation fraction", ".input_saturation_fraction", max),
)


def _headline_value(row: Mapping[str, Any], suffix: str, pick: Any) -> float | None:
    values = [v for k, v in row.items() if k.endswith(suffix) and isinstance(v, int | float)
              and not isinstance(v, bool) and math.isfinite(v)]
    return float(pick(values)) if values else None


def _interval_cells(values: Sequence[float]) -> str:
    mean, sd, lo, hi = t_interval(values)
    sd_text = f"{sd:.3g}" if math.isfinite(sd) else "–"
    ci = f"[{lo:.4g}, {hi:.4g}]" if math.isfinite(lo) else "– (fewer than 3 seeds)"
    return f"{len(values)} | {mean:.4g} | {sd_text} | {ci}"


def headline_markdown(groups: Sequence[VariantRuns]) -> list[str]:
    """Per variant: mean, sd and 95 % t interval over its ok seeds of the main errors and saturation
    fractions (worst robot of each run), and the share of runs in which robots touched."""
    lines = ["## Headline", "",
             "Per variant, over its runs with status ok: n, mean, sample sd and the 95 % Student t interval of "
             "the mean (none below 3 seeds). Each run contributes its worst robot's value.", "",
             "| scenario | variant | quantity | n | mean | sd | 95 % interval |", "|---|---|---|---|---|---|---|"]
    for g in groups:
        rows = [r for r in g.rows if r["status"] == "ok"]
        label = g.label.replace("|", "\\|")
        for name, suffix, pick in HEADLINE:
            values = [v for v in (_headline_value(r, suffix, pick) for r in rows) if v is not None]
            if values:
                lines.append(f"| {g.scenario} | {label} | {name} | {_interval_cells(values)} |")
        touched = sum(bool(r.get("collision", False)) for r in rows)  # a row without the key: no contact
        share = f"{touched / len(rows):.0%}" if rows else "–"
        lines.append(f"| {g.scenario} | {label} | runs with collision | {len(rows)} | {share} ({touched}/{len(rows)}) "
                     "| | |")
    return [*lines, ""]


# results.md's safety-filter columns: (header, results.csv column, format)
FILTER_COLUMNS = (
    ("steps changed", "safety_filter.steps_changed", "{:.0f}"),
    ("deviation cost [cmd units²]", "safety_filter.deviation_cost", "{:.4g}"),
    ("deviation cost [(m/s²)²]", "safety_filter.deviation_cost_acc", "{:.4g}"),
    ("min clearance [m]", "min_clearance_m", "{:.4g}"),
    ("solver failures", "safety_filter.solver_failures", "{:.0f}"),
    ("fallbacks", "safety_filter.fallbacks", "{:.0f}"),
    ("deadlock [s]", "safety_filter.deadlock_s", "{:.3g}"),
)


def filter_markdown(groups: Sequence[VariantRuns]) -> list[str]:
    """results.md's safety-filter section: one line per filtered run (world) that finished, with
    what the filter did (docs/safety-filter.md §6); nothing when no run was filtered."""
    lines = []
    for g in groups:
        label = g.label.replace("|", "\\|")
        for r in g.rows:
            if r.get("safety_filter.steps_changed") is None:
                continue
            cells = []
            for _, key, fmt in FILTER_COLUMNS:
                v = r.get(key)
                ok = isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
                cells.append(fmt.format(v) if ok else "–")
            lines.append(f"| {g.scenario} | {label} | {r.get('seed')} | `{r['run_id']}` | " + " | ".join(cells) + " |")
    if not lines:
        return []
    return ["## Safety filter", "",
            "One line per filtered run: steps on which the filter changed a command, the deviation cost "
            "Σ|u − û|² in the commands' units and as the barrier points' acceleration, the minimum clearance "
            "between footprints, steps whose program failed (the robots braked) and the braking robot-steps, "
            "and the time during which any robot was deadlocked (below 1 cm/s with its goal over 5 cm away "
            "for over 1 s; docs/safety-filter.md §6).", "",
            "| scenario | variant | seed | run | " + " | ".join(h for h, _, _ in FILTER_COLUMNS) + " |",
            "|---|---|---|---|" + "---|" * len(FILTER_COLUMNS), *lines, ""]


def results_markdown(groups: Sequence[VariantRuns], title: str, seedless: Sequence[str] = ()) -> str:
    """The headline table, then one table per scenario: a row per metric, a column per variant,
    mean ± std over ok seeds."""
    lines = [f"# {title}", "", *headline_markdown(groups), *filter_markdown(groups), "## All metrics", "",
             "Cells: mean ± sample standard deviation over the seeds' runs with status ok (one value: a single "
             "run; –: undefined, see docs/batch.md), with how many runs have a value beside it where some have "
             "none and always for a settling time (`2/3 settled`: the third run never settled, and the mean is "
             "of the two that did). Units are in the metric names.", ""]
    by_file: dict[str, list[VariantRuns]] = {}
    for g in groups:
        by_file.setdefault(g.scenario_file, []).append(g)
    for file, gs in by_file.items():
        lines += [f"### {gs[0].scenario} (`{file}`)", ""]
        if file in seedless:
            lines += [f"**The seeds of this scenario cannot change anything** (no start jitter, sensor noise, "
                      f"parameter uncertainty or radio jitter/loss): its {len(gs[0].specs)} seeds per variant are "
                      "repeats of one run, and their spread is zero by construction, not a measured spread.", ""]
        lines.append("| metric | " + " | ".join(g.label.replace("|", "\\|") for g in gs) + " |")
        lines.append("|---|" + "---|" * len(gs))
        lines.append("| runs ok | " + " | ".join(f"{sum(r['status'] == 'ok' for r in g.rows)}/{len(g.specs)}"
                                                 for g in gs) + " |")
        lines.append("| collision | " + " | ".join(_collision_cell(g.rows) for g in gs) + " |")
        ok_rows = [[r for r in g.rows if r["status"] == "ok"] for g in gs]
        for key in _metric_keys([r for g in gs for r in g.rows]):
            lines.append(f"| {key} | " + " | ".join(_stat(key, [r.get(key) for r in rows]) for rows in ok_rows) + " |")
        lines.append("")
    failed = [(g, r) for g in groups for r in g.rows if r["status"] != "ok"]
    if failed:
        lines += ["### Failed runs", ""]
        lines += [f"- `{r['run_id']}`: {r['reason']}" for _, r in failed]
        lines.append("")
    return "\n".join(lines)


def figure_runs(group: VariantRuns, store: ResultStore) -> figures.Shown | None:
    """Every seed of the group with a stored trajectory, in seed order, for the time-series figures."""
    trajs = tuple(read_npz(path) for path in (store.folder(spec) / "trajectory.npz" for spec in group.specs)
                  if path.is_file())
    return figures.Shown(group.label, trajs) if trajs else None


def variants_of(groups: Sequence[VariantRuns]) -> list[spread.Variant]:
    """The groups' ok rows as variants of the spread figures."""
    return [spread.Variant(g.label, [r for r in g.rows if r["status"] == "ok"], dict(g.specs[0].overrides))
            for g in groups]


def spread_figures(groups: Sequence[VariantRuns], name: str, width: float | None = None) -> dict[str, Figure]:
    """Distribution over seeds (when some variant has two or more ok seeds) and, for a sweep,
    one metric-versus-parameter figure per numeric parameter."""
    variants = variants_of(groups)
    keys = spread.headline_keys(variants)
    if not keys:
        return {}
    figs: dict[str, Figure] = {}
    if any(len(v.rows) > 1 for v in variants):
        figs["seeds"] = spread.seeds_figure(variants, keys, name, width)
    for k, param in enumerate(spread.numeric_params(variants)):
        figs[f"sweep{k + 1}"] = spread.sweep_figure(variants, keys, param, name, width)
    return figs


def write_figures(plan: Plan, groups: Sequence[VariantRuns], out: Path, formats: Sequence[str] = ("png",),
                  width: float | None = None) -> dict[str, list[Path]]:
    """Figures per scenario file under out/figures, in each format, `width` inches wide (None: each
    panel at its natural size); scenario file -> written paths."""
    store = ResultStore(out)
    written: dict[str, list[Path]] = {}
    stems: dict[str, int] = {}
    by_file: dict[str, list[VariantRuns]] = {}
    for g in groups:
        by_file.setdefault(g.scenario_file, []).append(g)
    for file, gs in by_file.items():
        shown = [s for s in (figure_runs(g, store) for g in gs) if s is not None]
        if not shown:
            continue
        name = gs[0].scenario
        stems[name] = stems.get(name, 0) + 1
        stem = name if stems[name] == 1 else f"{name}_{stems[name]}"
        sc = plan.scenarios[gs[0].specs[0].index]
        figs = {**figures.scenario_figures(shown, name, sc.obstacles, width), **spread_figures(gs, name, width)}
        written[file] = [p for kind, fig in figs.items()
                         for p in figures.save(fig, safe_join(out, "figures", f"{stem}_{kind}"), formats)]
    return written


def _link(path: Path | None, out: Path, text: str) -> str:
    if path is None or not path.is_file():
        return "–"
    try:
        return f"[{text}]({path.resolve().relative_to(out.resolve()).as_posix()})"
    except ValueError:  # outside the results folder (--rerun-dir elsewhere): an absolute link
        return f"[{text}]({path.resolve().as_uri()})"


def runs_table(specs: Sequence[RunSpec], out: Path) -> list[str]:
    """One line per run: its folder's files, its recording and video where written."""
    store = ResultStore(out)
    lines = ["| run | scenario.toml | metrics | trajectory | recording | video |", "|---|---|---|---|---|---|"]
    for spec in specs:
        folder = store.folder(spec)
        video = Path(spec.video) if spec.video else None
        lines.append(f"| `{spec.run_id}` | {_link(folder / 'scenario.toml', out, 'toml')} | "
                     f"{_link(folder / 'metrics.json', out, 'json')} | {_link(folder / 'trajectory.npz', out, 'npz')} | "
                     f"{_link(Path(spec.rerun) if spec.rerun else None, out, 'rrd')} | {_link(video, out, 'mp4')} |")
    return lines


def report_markdown(plan: Plan, result: BatchResult, groups: Sequence[VariantRuns], written: Mapping[str, list[Path]],
                    out: Path, title: str) -> str:
    prov = plan.provenance
    n_ok = sum(r["row"]["status"] == "ok" for r in result.records)
    lines = [f"# {title}", "",
             f"{len(plan.specs)} runs, {n_ok} ok, {len(plan.specs) - n_ok} failed or missing. "
             f"formation_mj {prov.get('formation_mj', '?')}, git {prov.get('git', '?')}, "
             f"MuJoCo {prov.get('mujoco', '?')}.", "",
             "- [results.csv](results.csv): one row per run, every metric (docs/batch.md defines them)",
             "- [results.md](results.md): the headline table, then mean ± std over seeds of every metric",
             "- [timings.csv](timings.csv): wall time and real-time factor per run",
             "- `runs/<run_id>/`: metrics.json, trajectory.npz and the effective scenario.toml of each run "
             "(`formation-mj run` it to repeat the run bit for bit; table at the end)", "",
             *headline_markdown(groups)]
    by_file: dict[str, list[VariantRuns]] = {}
    for g in groups:
        by_file.setdefault(g.scenario_file, []).append(g)
    for file, gs in by_file.items():
        spec = gs[0].specs[0]
        lines += [f"## {gs[0].scenario}", "",
                  f"`{file}` (sha256 {spec.sha256[:12]}), plant {spec.plant}, {spec.duration:g} s simulated, "
                  f"{len(gs[0].specs)} seed(s) per variant. Compared: " + "; ".join(f"**{g.label}**" for g in gs) + ".",
                  "", "Paths, errors, inputs and diagnostics show every seed of each variant (thin lines, their "
                  "median bold); the distribution and sweep figures use every seed that ran ok and say how "
                  "many of them have each value (a run that never settled has no settling time).", ""]
        paths = written.get(file, [])
        for png in (p for p in paths if p.suffix == ".png"):
            others = [p for p in paths if p.stem == png.stem and p.suffix != ".png"]
            extra = " (" + ", ".join(f"[{p.suffix[1:]}]({p.relative_to(out).as_posix()})" for p in others) + ")" \
                if others else ""
            lines += [f"![{png.stem}]({png.relative_to(out).as_posix()}){extra}", ""]
        if not any(p.suffix == ".png" for p in paths):
            lines += [f"- [{p.name}]({p.relative_to(out).as_posix()})" for p in paths] + [""]
    lines += contact_lines(result, out)
    failed = [r["row"] for r in result.records if r["row"]["status"] != "ok"]
    if failed:
        lines += ["## Failed runs", ""] + [f"- `{r['run_id']}`: {r['reason']}" for r in failed] + [""]
    lines += ["## Runs", "", *runs_table(plan.specs, out), ""]
    return "\n".join(lines)


def write_reports(plan: Plan, result: BatchResult, out: str | Path, title: str, *,
                  formats: Sequence[str] = ("png",), figure_width: float | None = None) -> list[Path]:
    """results.md, the figures (in each of `formats`, `figure_width` inches wide) and report.md;
    returns the paths written."""
    out = Path(out)
    groups = group_runs(plan, result)
    paths = [atomic_write_text(out / "results.md", results_markdown(groups, f"{title}: results", plan.seedless))]
    written = write_figures(plan, groups, out, formats, figure_width)
    paths += [p for ps in written.values() for p in ps]
    paths.append(atomic_write_text(out / "report.md",
                                   report_markdown(plan, result, groups, written, out, title)))
    return paths
