"""What the laws see: sensor noise on their own state, and the leader state as the radio delivers it.

The radio carries each `follows` link (a robot's state to the robots following it). A message
is sent at the update rate, arrives after the fixed delay plus a uniform random jitter, or is
lost; a follower uses the latest message received (by send time). If the leader fails, or no
message arrives for `timeout`, the follower switches to a virtual leader extrapolated from the
last received state at its last velocities (or holding it), and back when messages resume.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from formation_mj.control.base import RobotState
from formation_mj.scenario.options import Communication, LeaderFailure, SensorNoise, select


def extrapolate(s: RobotState, t: float) -> RobotState:
    """The state a unicycle at `s` reaches at time t with constant (u, omega)."""
    dt = t - s.stamp
    th = s.theta + s.omega * dt
    if abs(s.omega) > 1e-9:
        x = s.x + s.u / s.omega * (math.sin(th) - math.sin(s.theta))
        y = s.y - s.u / s.omega * (math.cos(th) - math.cos(s.theta))
    else:
        x, y = s.x + s.u * dt * math.cos(s.theta), s.y + s.u * dt * math.sin(s.theta)
    return replace(s, x=x, y=y, theta=th, a=0.0, alpha=0.0, stamp=t)


class Sensors:
    """Gaussian noise and biases on the measured pose and velocities of selected robots."""

    def __init__(self, noise: SensorNoise, names: Sequence[str], roles: Sequence[str], rng: np.random.Generator):
        self.noise, self.rng = noise, rng
        self.selected = np.array(sorted(set(select(noise.robots, names, roles))), int)
        n = noise
        # per column of a state row: the bias and the standard deviation (w is not measured noisily)
        self._columns = np.array([0, 1, 2, 3, 5])
        self._bias = np.array([n.position_bias[0], n.position_bias[1], n.heading_bias, 0.0, 0.0])
        self._sigma = np.array([n.position, n.position, n.heading, n.velocity, n.yaw_rate])

    def measure(self, rows: np.ndarray) -> np.ndarray:
        """Noisy copies of (R, >= 6) state rows (x, y, theta, u, w, omega, ...): one draw of five
        normals per selected robot, in robot order."""
        out = rows.copy()
        e = self.rng.standard_normal((len(self.selected), 5))
        out[np.ix_(self.selected, self._columns)] += self._bias + self._sigma * e
        return out


class Link:
    """One follows-link: messages from the followed robot to one follower."""

    def __init__(self, comm: Communication | None, period: float, rng: np.random.Generator):
        self.comm, self.period, self.rng = comm, period, rng
        self.inbox: list[tuple[float, RobotState]] = []  # (arrival time, state)
        self.latest: RobotState | None = None
        self._next_send = 0.0

    def send(self, t: float, state: RobotState) -> None:
        c = self.comm
        if c is None:
            self.latest = state
            return
        if t + 1e-12 < self._next_send:
            return
        self._next_send = self._next_send + 1.0 / c.rate_hz if math.isfinite(c.rate_hz) else t
        lost = c.loss > 0 and self.rng.random() < c.loss
        delay = c.delay + (self.rng.uniform(0.0, c.jitter) if c.jitter > 0 else 0.0)
        if not lost:
            self.inbox.append((t + delay, state))

    def receive(self, t: float) -> RobotState | None:
        if self.comm is not None:
            arrived = [m for m in self.inbox if m[0] <= t + 1e-12]
            if arrived:
                newest = max(arrived, key=lambda m: m[1].stamp)[1]
                if self.latest is None or newest.stamp > self.latest.stamp:
                    self.latest = newest
                self.inbox = [m for m in self.inbox if m[0] > t + 1e-12]
        return self.latest


class Radio:
    """All follows-links of a scenario, with the leader-failure fallback."""

    def __init__(self, links: dict[int, int], comm: Communication | None, failure: LeaderFailure | None,
                 leader: int | None, period: float, rng: np.random.Generator):
        self.links = {j: Link(comm, period, rng) for j in links}
        self.source = dict(links)  # follower index -> followed robot index
        self.failure, self.leader = failure, leader
        self.fallback = dict.fromkeys(links, False)

    def step(self, t: float, states: Sequence[RobotState]) -> dict[int, RobotState]:
        """The followed robot's state as each follower has it at time t."""
        out = {}
        for j, link in self.links.items():
            src = self.source[j]
            silent = self.failure is not None and src == self.leader and self.failure.mode == "silent" \
                and t + 1e-12 >= self.failure.t
            if not silent:
                link.send(t, states[src])
            got = link.receive(t)
            timeout = self.failure.timeout if self.failure is not None else math.inf
            stale = got is None or t - got.stamp > timeout + 1e-9
            self.fallback[j] = bool(stale and self.failure is not None and got is not None)
            if self.fallback[j]:
                assert got is not None and self.failure is not None  # what `fallback[j]` says
                got = extrapolate(got, t) if self.failure.fallback == "extrapolate" else replace(got, u=0.0, omega=0.0)
            out[j] = got if got is not None else states[src]
        return out
