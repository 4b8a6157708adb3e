"""The loop's trajectory arrays: one sample per control step, an open-ended loop's records grown by
a chunk, each world's arrays cut out of the batch's at the end (`LoopResult`), and the formation
errors computed from the recorded poses (README "Metrics")."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from formation_mj import trajectory as layout
from formation_mj.control.base import ReferenceSample
from formation_mj.control.geometry import wrap
from formation_mj.scenario.schema import VIRTUAL_LEADER

if TYPE_CHECKING:
    from formation_mj.sim.groups import Group, Robot
    from formation_mj.sim.world import World


@dataclass
class LoopResult:
    status: str
    reason: str
    arrays: dict[str, np.ndarray]
    steps: int  # control steps completed (samples = steps + 1 unless failed at step 0)
    extra: dict = field(default_factory=dict)


def declared_keys(robots: Sequence[Robot]) -> list[str]:
    """The keys of a world's per-sample arrays in their declared order (formation_mj.trajectory),
    then each law's diagnostic signals."""
    return [k.name for k in layout.SAMPLES] + [f"{layout.DIAG_PREFIX}{rb.name}/{s}" for rb in robots
                                              for s in rb.law.signals]


def record_state(arrays: dict, k: int, truth: np.ndarray, rates: np.ndarray, steer: np.ndarray,
                 ref: ReferenceSample | None) -> None:
    """Sample k of the true states, wheel rates, steering angles and the reference."""
    arrays["pose"][k] = truth[:, :3]
    arrays["vel"][k] = truth[:, 3:6]
    arrays["steer"][k] = steer
    arrays["wheel_rate"][k] = rates
    if ref is not None:
        arrays["reference"][k] = (ref.p[0], ref.p[1], ref.theta)


def record_nominal_body(arrays: dict, k: int, truth: np.ndarray, rates: np.ndarray, period: float) -> None:
    """The nominal model has no wheel or 3-D state: the rolling angle, trapezoidal over the
    rates, and the planar pose as a 3-D pose."""
    arrays["wheel_angle"][k] = np.where(np.isfinite(rates), 0.0, np.nan) if k == 0 else \
        arrays["wheel_angle"][k - 1] + 0.5 * period * (arrays["wheel_rate"][k - 1] + rates)
    arrays["pos3"][k, :, :2] = truth[:, :2]
    arrays["pos3"][k, :, 2] = 0.0
    half = truth[:, 2] / 2
    arrays["quat"][k] = 0.0
    arrays["quat"][k, :, 0], arrays["quat"][k, :, 3] = np.cos(half), np.sin(half)


def formation_errors(arrays: dict, robots: Sequence[Robot], index: dict[str, int], leader: int | None) -> None:
    """l, psi, slots and errors of every follower, and the leader's tracking error, from the
    recorded poses in one vectorised pass (the definitions of README "Metrics")."""
    pose, ref = arrays["pose"], arrays["reference"]
    if leader is not None:
        arrays["tracking_error"][:] = np.hypot(pose[:, leader, 0] - ref[:, 0], pose[:, leader, 1] - ref[:, 1])
    for i, rb in enumerate(robots):
        if rb.follows is None:
            continue
        lead = ref if rb.follows == VIRTUAL_LEADER else pose[:, index[rb.follows]]
        d = rb.params.lookahead
        me = pose[:, i]
        p = me[:, :2] + d * np.column_stack([np.cos(me[:, 2]), np.sin(me[:, 2])])
        rel = p - lead[:, :2]
        l = np.hypot(rel[:, 0], rel[:, 1])
        psi = wrap(np.arctan2(rel[:, 1], rel[:, 0]) - lead[:, 2])
        l_d, psi_d = arrays["l_d"][:, i], arrays["psi_d"][:, i]
        slot = lead[:, :2] + l_d[:, None] * np.column_stack([np.cos(lead[:, 2] + psi_d), np.sin(lead[:, 2] + psi_d)])
        arrays["l"][:, i], arrays["psi"][:, i] = l, psi
        arrays["distance_error"][:, i] = l - l_d
        # a slot on the leader itself (l_d = 0, seed 003's virtual leader) has no bearing
        arrays["bearing_error"][:, i] = np.where(l_d > 0, wrap(psi - psi_d), np.nan)
        arrays["slot"][:, i] = slot
        arrays["position_error"][:, i] = np.hypot(*(p - slot).T)


def grow(arrays: dict[str, np.ndarray], contacts: np.ndarray, groups: Sequence[Group], more: int,
         period: float) -> np.ndarray:
    """The per-sample arrays (in place), the groups' diagnostics and the (n, W, 2) contact counts,
    `more` samples longer, filled as allocated; returns the contact counts."""
    for key, a in arrays.items():
        arrays[key] = np.concatenate([a, np.full((more, *a.shape[1:]), layout.LAYOUT[key].fill, a.dtype)])
    arrays["t"] = np.arange(len(arrays["t"])) * period
    for g in groups:
        for s, block in g.diag.items():
            g.diag[s] = np.concatenate([block, np.full((more, block.shape[1]), np.nan)])
    return np.concatenate([contacts, np.zeros((more, *contacts.shape[1:]), np.int64)])


def world_result(w: World, arrays: Mapping[str, np.ndarray], contacts: np.ndarray, groups: Sequence[Group],
                 columns: Mapping[str, np.ndarray], own_references: Mapping[int, np.ndarray]) -> LoopResult:
    """World w's arrays out of the batch's: its rows and wheels, its (n, 2) `contacts`, `columns` that
    replace the batch's (its reference), each leader's own reference by its index, its slots and
    diagnostics, cut after its last recorded step, with the formation errors."""
    n = len(arrays["t"])
    wheels = max(rb.params.n_wheels for rb in w.robots)
    own: dict[str, np.ndarray] = {}
    for key, a in arrays.items():
        axes = layout.LAYOUT[key].axes
        if len(axes) > 1 and axes[1] == "R":
            a = a[:, w.rows]
            if len(axes) > 2 and axes[2] == "W":
                a = a[:, :, :wheels]
        own[key] = a.copy()
    own["robot_contacts"], own["obstacle_contacts"] = contacts[:, 0].copy(), contacts[:, 1].copy()
    own.update(columns)
    for i, column in own_references.items():
        own["robot_reference"][:, i] = column
    for start, slots in w.slot_log:
        own["l_d"][start:], own["psi_d"][start:] = slots[:, 0], slots[:, 1]
    for g in groups:
        for col, i in enumerate(g.robots):
            if w.offset <= i < w.rows.stop:
                for s, block in g.diag.items():
                    own[f"{layout.DIAG_PREFIX}{w.robots[i - w.offset].name}/{s}"] = block[:, col].copy()
    own = {key: own[key] for key in declared_keys(w.robots) if key in own}
    keep = w.recorded + 1  # less than n when it failed, or an open-ended run stopped early
    if keep < n:
        own = {key: (a[:keep] if a.ndim and a.shape[0] == n else a) for key, a in own.items()}
    # after the cut above: the events are a list of their own, not one row per sample
    own["contact_events"] = np.concatenate([np.zeros((0, 4)), *w.contact_events])
    formation_errors(own, w.robots, w.local, w.leader)
    return LoopResult(w.status, w.reason, own, w.recorded)
