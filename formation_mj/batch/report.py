"""Readable summaries of a batch: results.md (mean ± std over seeds of every metric, per scenario
and compared variant), the figures of each scenario, and report.md linking them. Deterministic:
no wall times, no dates, so two identical batches write identical files."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from formation_mj.batch import figures
from formation_mj.batch.execute import BatchResult
from formation_mj.batch.plan import Plan
from formation_mj.batch.results import HEAD, PARAM_PREFIX, TAIL, ResultStore, cell
from formation_mj.batch.specs import RunSpec
from formation_mj.record.files import atomic_write_text, read_npz
from formation_mj.record.paths import safe_join

NOT_STATS = {"status", "reason"}


@dataclass
class Group:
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


def group_runs(plan: Plan, result: BatchResult) -> list[Group]:
    """Groups in matrix order; rows of finished runs only."""
    rows = {r["row"]["run_id"]: r["row"] for r in result.records}
    groups: dict[tuple[str, str], Group] = {}
    for spec in plan.specs:
        label = variant_label(spec, plan)
        g = groups.setdefault((spec.scenario_file, label), Group(spec.scenario_file, spec.scenario, label, [], []))
        g.specs.append(spec)
        if spec.run_id in rows:
            g.rows.append(rows[spec.run_id])
    return list(groups.values())


def _stat(values: Sequence[Any]) -> str:
    x = np.array([v for v in values if isinstance(v, int | float) and not isinstance(v, bool) and v is not None
                  and math.isfinite(v)], float)
    if x.size == 0:
        return "–"
    if x.size == 1:
        return f"{x[0]:.4g}"
    return f"{np.mean(x):.4g} ± {np.std(x, ddof=1):.2g}"


def _metric_keys(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    skip = set(HEAD) | set(TAIL) | NOT_STATS
    return list(dict.fromkeys(k for r in rows for k in r if k not in skip and not k.startswith(PARAM_PREFIX)))


def results_markdown(groups: Sequence[Group], title: str) -> str:
    """One table per scenario: a row per metric, a column per variant, mean ± std over ok seeds."""
    lines = [f"# {title}", "",
             "Cells: mean ± sample standard deviation over the seeds' runs with status ok (one value: a single "
             "run; –: undefined, see docs/batch.md). Units are in the metric names.", ""]
    by_file: dict[str, list[Group]] = {}
    for g in groups:
        by_file.setdefault(g.scenario_file, []).append(g)
    for file, gs in by_file.items():
        lines += [f"## {gs[0].scenario} (`{file}`)", ""]
        lines.append("| metric | " + " | ".join(g.label.replace("|", "\\|") for g in gs) + " |")
        lines.append("|---|" + "---|" * len(gs))
        lines.append("| runs ok | " + " | ".join(f"{sum(r['status'] == 'ok' for r in g.rows)}/{len(g.specs)}"
                                                 for g in gs) + " |")
        ok_rows = [[r for r in g.rows if r["status"] == "ok"] for g in gs]
        for key in _metric_keys([r for g in gs for r in g.rows]):
            lines.append(f"| {key} | " + " | ".join(_stat([r.get(key) for r in rows]) for rows in ok_rows) + " |")
        lines.append("")
    failed = [(g, r) for g in groups for r in g.rows if r["status"] != "ok"]
    if failed:
        lines += ["## Failed runs", ""]
        lines += [f"- `{r['run_id']}`: {r['reason']}" for _, r in failed]
        lines.append("")
    return "\n".join(lines)


def figure_runs(group: Group, store: ResultStore) -> figures.Shown | None:
    """The group's first seed with a stored trajectory, for the figures."""
    for spec in group.specs:
        path = store.folder(spec) / "trajectory.npz"
        if path.is_file():
            return figures.Shown(group.label, read_npz(path))
    return None


def write_figures(plan: Plan, groups: Sequence[Group], out: Path) -> dict[str, list[Path]]:
    """PNG figures per scenario file under out/figures; scenario file -> written paths."""
    store = ResultStore(out)
    written: dict[str, list[Path]] = {}
    stems: dict[str, int] = {}
    by_file: dict[str, list[Group]] = {}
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
        figs = figures.scenario_figures(shown, name, sc.obstacles)
        written[file] = [figures.save(fig, safe_join(out, "figures", f"{stem}_{kind}.png")) for kind, fig in figs.items()]
    return written


def report_markdown(plan: Plan, result: BatchResult, groups: Sequence[Group], written: Mapping[str, list[Path]],
                    out: Path, title: str) -> str:
    prov = plan.provenance
    n_ok = sum(r["row"]["status"] == "ok" for r in result.records)
    lines = [f"# {title}", "",
             f"{len(plan.specs)} runs, {n_ok} ok, {len(plan.specs) - n_ok} failed or missing. "
             f"formation_mj {prov.get('formation_mj', '?')}, git {prov.get('git', '?')}, "
             f"MuJoCo {prov.get('mujoco', '?')}.", "",
             "- [results.csv](results.csv): one row per run, every metric (docs/batch.md defines them)",
             "- [results.md](results.md): mean ± std over seeds",
             "- [timings.csv](timings.csv): wall time and real-time factor per run",
             "- `runs/<run_id>/`: metrics.json and trajectory.npz of each run", ""]
    by_file: dict[str, list[Group]] = {}
    for g in groups:
        by_file.setdefault(g.scenario_file, []).append(g)
    for file, gs in by_file.items():
        spec = gs[0].specs[0]
        lines += [f"## {gs[0].scenario}", "",
                  f"`{file}` (sha256 {spec.sha256[:12]}), plant {spec.plant}, {spec.duration:g} s simulated, "
                  f"{len(gs[0].specs)} seed(s) per variant. Compared: " + "; ".join(f"**{g.label}**" for g in gs) + ".",
                  "", "Figures show each variant's first seed.", ""]
        for path in written.get(file, []):
            rel = path.relative_to(out).as_posix()
            lines += [f"![{path.stem}]({rel})", ""]
    failed = [r["row"] for r in result.records if r["row"]["status"] != "ok"]
    if failed:
        lines += ["## Failed runs", ""] + [f"- `{r['run_id']}`: {r['reason']}" for r in failed] + [""]
    return "\n".join(lines)


def write_reports(plan: Plan, result: BatchResult, out: str | Path, title: str) -> list[Path]:
    """results.md, the figures and report.md; returns the paths written."""
    out = Path(out)
    groups = group_runs(plan, result)
    paths = [atomic_write_text(out / "results.md", results_markdown(groups, f"{title}: results"))]
    written = write_figures(plan, groups, out)
    paths += [p for ps in written.values() for p in ps]
    paths.append(atomic_write_text(out / "report.md", report_markdown(plan, result, groups, written, out, title)))
    return paths
