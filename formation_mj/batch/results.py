"""The results folder of a batch: one folder per run, and the tables assembled from them.

    DIR/runs/<run_id>/trajectory.npz, metrics.json   what `formation-mj run` writes
    DIR/runs/<run_id>/scenario.toml                   the effective scenario: `formation-mj run` it to repeat the run
    DIR/runs/<run_id>/timing.json                     wall time of the run
    DIR/runs/<run_id>/row.json                        its results.csv row, resume key and the SHA-256 of the
                                                  three files above, written last
    DIR/results.csv, DIR/timings.csv                  one row per run of the batch, in matrix order

Every file is written atomically (temporary file + rename). `row.json` marks a run as finished: a
run whose `row.json` holds the same resume key, and whose files still have the digests it records,
is not computed again (a truncated trajectory.npz or an emptied metrics.json is run again).
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from formation_mj.batch.specs import RunSpec
from formation_mj.batch.worker import Outcome
from formation_mj.paths import safe_join
from formation_mj.record.files import atomic_write_text, write_json, write_npz

HEAD = ["run_id", "scenario", "leader_controller", "follower_controller", "seed", "plant", "duration_s"]
TAIL = ["formation_mj_version", "git", "mujoco_version", "scenario_sha256"]
NOT_METRICS = ("role", "controller")
PARAM_PREFIX = "param."


def flatten_metrics(metrics: Mapping[str, Any]) -> dict[str, Any]:
    """`collision` first, then sim_time_s, `robots.<name>.<metric>` -> `<name>.<metric>`,
    `formation.<metric>` kept, then the contacts: `contacts.<category>.steps` and
    `.max_penetration_m`, `min_clearance_m` and `expected_contact`."""
    out: dict[str, Any] = {"collision": metrics.get("collision"), "sim_time_s": metrics.get("sim_time_s")}
    for name, values in metrics.get("robots", {}).items():
        for key, value in values.items():
            if key not in NOT_METRICS:
                out[f"{name}.{key}"] = value
    for key, value in metrics.get("formation", {}).items():
        out[f"formation.{key}"] = value
    for category, c in metrics.get("contacts", {}).items():
        out[f"contacts.{category}.steps"] = c.get("steps")
        out[f"contacts.{category}.max_penetration_m"] = c.get("max_penetration_m")
    if "contacts" in metrics:
        out["min_clearance_m"] = metrics.get("min_clearance_m")
        out["expected_contact"] = metrics.get("expected_contact")
    for key, value in (metrics.get("safety_filter") or {}).items():  # the world's totals of the filter
        if isinstance(value, int | float) and not isinstance(value, bool):
            out[f"safety_filter.{key}"] = value
    return out


def labels(spec: RunSpec) -> dict[str, Any]:
    """The columns that say which run a row is."""
    out: dict[str, Any] = {"run_id": spec.run_id, "scenario": spec.scenario,
                           "leader_controller": spec.leader_controller,
                           "follower_controller": spec.follower_controller, "seed": spec.seed, "plant": spec.plant,
                           "duration_s": spec.duration}
    for key, value in spec.overrides:
        out[PARAM_PREFIX + key] = value
    return out


def make_row(spec: RunSpec, outcome: Outcome, provenance: Mapping[str, str]) -> dict[str, Any]:
    """One results.csv row: labels, status, every deterministic metric, provenance. No wall times."""
    prov = outcome.metrics.get("provenance") or provenance
    return {
        **labels(spec),
        "status": outcome.status,
        "reason": outcome.reason,
        **flatten_metrics(outcome.metrics),
        "formation_mj_version": prov.get("formation_mj", ""),
        "git": prov.get("git", ""),
        "mujoco_version": prov.get("mujoco", ""),
        "scenario_sha256": spec.sha256,
    }


def make_timing(spec: RunSpec, outcome: Outcome) -> dict[str, Any]:
    m = outcome.metrics
    return {**labels(spec), "status": outcome.status, "sim_time_s": m.get("sim_time_s"),
            "wall_time_s": m.get("wall_time_s"), "real_time_factor": m.get("real_time_factor"),
            "total_wall_s": outcome.total_wall_s}


def cell(value: Any) -> str:
    """CSV text of a value: shortest round-trip floats; None and NaN as an empty cell."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, list | dict):
        return json.dumps(value, separators=(",", ":"))
    return str(value)


def columns(rows: Iterable[Mapping[str, Any]], head: Sequence[str] = HEAD, tail: Sequence[str] = TAIL) -> list[str]:
    """head, then params, then every other key in order of first appearance, then tail."""
    rows = list(rows)
    params = list(dict.fromkeys(k for r in rows for k in r if k.startswith(PARAM_PREFIX)))
    fixed = set(head) | set(tail) | set(params)
    middle = list(dict.fromkeys(k for r in rows for k in r if k not in fixed))
    present = {k for r in rows for k in r}
    return [*head, *params, *middle, *[k for k in tail if k in present or not rows]]


def csv_text(rows: Sequence[Mapping[str, Any]], header: Sequence[str]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for r in rows:
        w.writerow([cell(r.get(k)) for k in header])
    return buf.getvalue()


RUN_FILES = ("metrics.json", "trajectory.npz", "scenario.toml")  # what resume checks against row.json


def _digest(path: Path) -> str | None:
    """SHA-256 of a file's bytes; None when it cannot be read."""
    h = hashlib.sha256()
    try:
        with path.open("rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
    except OSError:
        return None
    return h.hexdigest()


class ResultStore:
    """Run folders under `out/runs/` and the tables built from them."""

    def __init__(self, out: str | Path):
        self.out = Path(out)

    def folder(self, spec: RunSpec) -> Path:
        return safe_join(self.out, "runs", spec.run_id)

    def stored(self, spec: RunSpec) -> dict[str, Any] | None:
        """The stored record of a finished run with the same resume key, else None."""
        folder = self.folder(spec)
        try:
            record = json.loads((folder / "row.json").read_text())
        except (OSError, ValueError):
            return None
        if not record.get("final") or record.get("key") != json.loads(json.dumps(spec.key)):
            return None
        digests = record.get("files")
        if not isinstance(digests, dict) or any(digests.get(f) != _digest(folder / f) for f in RUN_FILES):
            return None  # a file truncated, emptied or replaced since (or a row from before the digests)
        if spec.video and not Path(spec.video).is_file():  # a video asked for now, not rendered then
            return None
        return record

    def save(self, spec: RunSpec, outcome: Outcome, provenance: Mapping[str, str]) -> dict[str, Any]:
        """Write a run's files (row.json last, so a half-saved run is simply not finished)."""
        folder = self.folder(spec)
        if outcome.trajectory:
            write_npz(folder / "trajectory.npz", outcome.trajectory)
        if outcome.metrics:
            write_json(folder / "metrics.json", outcome.metrics)
        if outcome.scenario_toml:
            atomic_write_text(folder / "scenario.toml", outcome.scenario_toml)
        timing = make_timing(spec, outcome)
        write_json(folder / "timing.json", timing)
        record = {"key": spec.key, "final": not outcome.lost, "row": make_row(spec, outcome, provenance),
                  "timing": timing, "files": {f: _digest(folder / f) for f in RUN_FILES}}
        write_json(folder / "row.json", record)
        # what comes back from disk on resume: NaN -> null, exactly as a reader would see it
        return json.loads((folder / "row.json").read_text())

    def write_tables(self, records: Sequence[Mapping[str, Any] | None]) -> None:
        """results.csv and timings.csv from the records of the batch's runs, in matrix order
        (None: not finished yet, no row)."""
        done = [r for r in records if r is not None]
        rows = [r["row"] for r in done]
        atomic_write_text(self.out / "results.csv", csv_text(rows, columns(rows)))
        timings = [r["timing"] for r in done]
        tail = ["status", "sim_time_s", "wall_time_s", "real_time_factor", "total_wall_s"]
        atomic_write_text(self.out / "timings.csv", csv_text(timings, columns(timings, HEAD, tail)))
