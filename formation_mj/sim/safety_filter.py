"""The loop's safety filter (docs/safety-filter.md): each filtered world's `WorldFilter` built from
its scenario's `[safety] filter`, and the pass, after every group's input limits and before the
drive layer, that checks the commands of all such worlds at once (cbf/screen.py), filters each
world that the check leaves in doubt through its own filter, and records what it did."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from formation_mj.cbf.points import FIRST, LEVELS, cover_radius, offset
from formation_mj.cbf.screen import layout, levels, passing
from formation_mj.cbf.world_filter import WorldFilter
from formation_mj.scene.builder import WALL_HALF_THICKNESS

if TYPE_CHECKING:
    from formation_mj.sim.groups import Group, Robot
    from formation_mj.sim.states import StateList
    from formation_mj.sim.world import World


def world_filter(w: World, period: float) -> WorldFilter | None:
    """World w's filter from its scenario (None: not filtered). Car-like robots are never filtered
    (docs/safety-filter.md §5): they stay barriers to the others, moving at their measured velocity."""
    spec = w.scenario.safety_filter
    if spec is None:
        return None
    params = [rb.params for rb in w.robots]
    names = [rb.name for rb in w.robots]
    covered = np.array([(spec.robots is None or n in spec.robots) and not p.steered for n, p in zip(names, params, strict=True)])
    ahead = np.array([offset(p, spec.point_ahead) for p in params])
    radii = np.array([cover_radius(p, d) for p, d in zip(params, ahead, strict=True)])
    safe = radii[:, None] + radii[None, :] + spec.margin
    np.fill_diagonal(safe, np.nan)
    safe[~covered[:, None] & ~covered[None, :]] = np.nan
    discs = [(np.asarray(o.center, float)[:2], radii + _obstacle_radius(o) + spec.margin) for o in w.obstacles
             if spec.obstacles is None or o.name in spec.obstacles]
    half = w.scenario.arena_half_size
    # the walls' inner faces (scene/builder.py)
    walls = (half[0] - WALL_HALF_THICKNESS, half[1] - WALL_HALF_THICKNESS) if spec.walls and w.scenario.walls else None
    return WorldFilter(params, ahead, covered, safe, discs, walls, radii + spec.margin, spec.gain, period,
                       np.radians(spec.turn_deg), spec.form == "decentralised")


def _obstacle_radius(o) -> float:
    """A disc's radius, a box's circumscribed one (conservative)."""
    return float(o.radius) if o.radius > 0 else float(np.hypot(*o.half_size[:2]))


class LoopFilter:
    """The filters of a loop's worlds (those whose scenario asks for one), where each robot row's
    command lives (its group and row there), and the check of all of them at once (cbf/screen.py):
    each step, the worlds whose commands satisfy every barrier pass on untouched in a few array
    operations, and only the others run their own filter."""

    def __init__(self, worlds: Sequence[World], groups: Sequence[Group], period: float):
        self.filters = [(w, f) for w in worlds if (f := world_filter(w, period)) is not None]
        self.where = {int(i): (g, j) for g in groups for j, i in enumerate(g.robots)}
        self.groups, self.period = list(groups), period
        self.layout = layout([(range(w.rows.start, w.rows.stop), f) for w, f in self.filters])
        n = len(self.layout.robots)
        # every filter's last commands, as views of one array (WorldFilter.last)
        self.last, self.last_width = np.zeros((n, 3)), np.zeros(n, int)
        start = 0
        for w, f in self.filters:
            stop = start + (w.rows.stop - w.rows.start)
            f.last, f.last_width = self.last[start:stop], self.last_width[start:stop]
            start = stop
        slot = np.full(1 + max(self.where, default=0), -1)
        slot[self.layout.robots] = np.arange(n)
        # per group: its rows that are checked, and their places in the layout
        self._members = [(g, sel, slot[g.robots][sel]) for g in self.groups if (sel := slot[g.robots] >= 0).any()]

    def apply(self, k: int, states: StateList, arrays: dict, robots: Sequence[Robot]) -> None:
        """Filter the groups' commands of step k in every live filtered world; record the result;
        tell each law whose command changed what is applied now."""
        lay = self.layout
        u_hat, widths, level = self._commands()
        ok = passing(lay, states.rows[lay.robots], u_hat, widths, level, self.last, self.last_width)
        alive = np.array([w.alive for w, _ in self.filters], bool)
        through = ok & alive
        mine = through[lay.world]
        if mine.any():  # passed on untouched: record nothing changed; remember as the world's filter would
            rows = lay.robots[mine]
            for key in ("filter_changed", "filter_deviation", "filter_deviation_acc", "filter_fallback"):
                arrays[key][k, rows] = 0
            # a world with no filtered robot keeps its last commands (WorldFilter.filter returns early)
            keep = mine & np.bincount(lay.world[level > 0], minlength=len(ok))[lay.world].astype(bool)
            first = keep & (level == FIRST)
            self.last[first] = u_hat[first]
            self.last_width[keep] = np.where(first[keep], widths[keep], 0)
        touched: dict[int, Group] = {}
        for (w, f), go in zip(self.filters, alive & ~ok, strict=True):
            if go:
                self._one(k, w, f, states, arrays, touched)
        for g in touched.values():
            assert g.command is not None  # set above
            g.law.applied_rows(g.command)

    def _commands(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(N, 3) every checked robot's command after the input limits (zero-padded; a command
        wider than 3, wheel torques, is second order and left out), (N,) its width and its barrier
        order (`screen.levels`)."""
        n = len(self.layout.robots)
        u_hat, widths, raw, torque = np.zeros((n, 3)), np.zeros(n, int), np.zeros(n, int), np.zeros(n, bool)
        for g, sel, at in self._members:
            cmd = g.command  # every group has stepped
            assert cmd is not None
            width = cmd.shape[1]
            if width <= 3:
                u_hat[at, :width] = cmd[sel]
            widths[at], raw[at], torque[at] = width, LEVELS.get(g.kind, 0), g.kind == "wheel_torque"
        return u_hat, widths, levels(self.layout, raw, torque, widths)

    def _one(self, k: int, w: World, f: WorldFilter, states: StateList, arrays: dict, touched: dict[int, Group]) -> None:
        """World w through its own filter: its exact check and, where a barrier is violated, its program."""
        rows = range(w.rows.start, w.rows.stop)
        spots = [self.where[i] for i in rows]
        kinds = [g.kind for g, _ in spots]
        u_hat = [g.command[j] for g, j in spots]  # type: ignore[index]  # every group has stepped
        bounds = [_bounds(g, j) for g, j in spots]
        out = f.filter(kinds, u_hat, states.rows[w.rows], [states.rates[i] for i in rows], bounds)
        for i, (g, j), cmd, changed in zip(rows, spots, out.commands, out.changed, strict=True):
            if changed:
                if id(g) not in touched:  # the law's own array may be its state: write into a copy
                    g.command, touched[id(g)] = np.array(g.command, float), g
                g.command[j] = cmd  # type: ignore[index]
                arrays["command"][k, i, :len(cmd)] = cmd
        arrays["filter_changed"][k, w.rows] = out.changed
        arrays["filter_deviation"][k, w.rows] = out.deviation
        arrays["filter_deviation_acc"][k, w.rows] = out.deviation_acc
        arrays["filter_fallback"][k, w.rows] = out.fallback


def _bounds(g: Group, j: int) -> tuple[np.ndarray, np.ndarray]:
    """Row j's input limits of the group's command kind ((-inf, inf) where it has none)."""
    width = g.law.command_width
    b = g.bounds(g.kind, width)
    if b is None:
        return np.full(width, -np.inf), np.full(width, np.inf)
    return b[0][j], b[1][j]
