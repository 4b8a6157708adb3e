"""The references of a batch: each world's (its scenario's `[reference]`, which its leader and the
followers of its virtual leader track) and each leader's own (`[[robots]] reference`), the
distinct ones sampled at every control instant in one evaluation where they can be."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from formation_mj.control.base import ReferenceSample
from formation_mj.control.reference import Reference
from formation_mj.sim.world import World


class References:
    """The distinct references of the worlds' robots; `of_row[i]` is the one robot row i tracks
    (its own, else its world's; -1 for none), `of_world[j]` world j's."""

    def __init__(self, worlds: Sequence[World], n_steps: int, period: float):
        keys: dict[tuple, int] = {}
        self.refs: list[Reference | None] = []

        def index(key: tuple, ref: Reference | None) -> int:
            if key not in keys:
                keys[key] = len(self.refs)
                self.refs.append(ref)
            return keys[key]

        self.of_world, self.of_row = [], []
        for w in worlds:
            sc = w.scenario
            lead = sc.leader
            # equal reference tables from equal start poses and durations are one reference
            shared = index((repr(sc.reference), lead.pose if lead is not None else None, sc.duration), w.reference)
            rows = [shared if (own := sc.robot_references.get(r.name)) is None else
                    index((repr(r.reference), r.pose, sc.duration), own) for r in sc.robots]
            self.of_row += rows
            self.of_world.append(rows[w.leader] if w.leader is not None else shared)
        self.n_steps, self.period = n_steps, period
        times = np.arange(n_steps + 1) * period
        self._tables = []
        for ref in self.refs:
            try:
                self._tables.append(None if ref is None else ref.sample_many(times))
            except Exception:  # a plugin's reference: sampled step by step, its error fails the run there
                self._tables.append(None)

    def __len__(self) -> int:
        return len(self.refs)

    def at(self, j: int, k: int) -> ReferenceSample | None:
        """Distinct reference j at control step k (past the scenario's duration, as its
        `Reference` says: an open-ended loop)."""
        r, ref = self._tables[j], self.refs[j]
        if r is None or k > self.n_steps:
            return ref(k * self.period) if ref is not None else None
        return ReferenceSample(p=r["p"][k], dp=r["dp"][k], ddp=r["ddp"][k], theta=float(r["theta"][k]),
                               v=float(r["v"][k]), omega=float(r["omega"][k]), dv=float(r["dv"][k]),
                               domega=float(r["domega"][k]))

    def column(self, j: int, n: int) -> np.ndarray:
        """(n, 3) distinct reference j's pose (x, y, theta) at the first n control instants."""
        out = np.full((n, 3), np.nan)
        table = self._tables[j]
        first = 0
        if table is not None:
            first = min(n, self.n_steps + 1)
            out[:first, :2], out[:first, 2] = table["p"][:first], table["theta"][:first]
        for k in range(first, n):
            r = self.at(j, k)
            if r is not None:
                out[k] = (r.p[0], r.p[1], r.theta)
        return out
