"""The bench's safety-filter row (bench/safety_filter.py): on and off timed in one process, the
ratio against the issue's 1.3, and a verdict that fails when the ratio is above it."""

from __future__ import annotations

from formation_mj.bench import targets
from formation_mj.bench.safety_filter import TARGET, filter_timing, format_row


def test_the_row_times_on_and_off_and_the_filtered_formation_is_the_unfiltered_one() -> None:
    row = filter_timing(worlds=2, robots=3, steps=5, repeats=2)
    assert row["on"] > 0 and row["off"] > 0 and row["ratio"] == row["on"] / row["off"]
    # the bench formation keeps 0.3 m between robots moving in parallel: no barrier is near, so
    # the filter changes nothing and the filtered run is the unfiltered one, bit for bit
    assert row["changed_commands"] == 0 and row["identical_poses"]
    assert "on / off" in format_row(row) and f"target {TARGET:g}" in format_row(row)


def _result(ratio: float) -> dict:
    cbf = {"worlds": 16, "robots": 5, "control_hz": 100, "on": ratio * 1e-2, "off": 1e-2, "ratio": ratio,
           "target": TARGET, "changed_commands": 0, "identical_poses": True}
    return {"cases": [], "variants": [], "batch": {"efficiency": 1.0, "machine_efficiency": 1.0},
            "safety_filter": cbf}


def test_the_target_is_met_at_or_below_1_3_and_missed_above() -> None:
    for ratio, met in ((1.05, True), (1.3, True), (1.31, False)):
        [t] = [t for t in targets(_result(ratio)) if "safety filter" in t["target"]]
        assert t["met"] is met and t["limit"] == 1.3
