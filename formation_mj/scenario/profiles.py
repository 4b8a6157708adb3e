"""The closed vocabulary of leader references: a scenario's `[reference]` table -> exact samples.

Scenario files are data: a reference is one of the types in the `REFERENCE_TYPES` registry, built from
numbers by `build_reference`, never evaluated as code; a plugin may add a type in Python with
`register_reference`, which scenarios then name like any other. Every type gives analytic p, dp,
ddp (and the third derivative, so dv and domega are analytic too); the `velocity` type integrates
its unicycle to round-off (closed-form heading, Gauss-Legendre position). docs/references.md is
the user's reference, with the derivations and a TOML example per type.

Sources: seed 000 sinusoid p_w(t) (docs/models.md §2.5), seed 001 v = 1.5 + t/(t+10)
(§3.4), seed 002 circle and v = 0.5, omega = sin t (§4.6), seed 004 eq. 7 paths y = f(x)
driven by eq. 9 x_d = a sin(2 pi t / P) with reversal (§6.2).
"""

from __future__ import annotations

import math
from abc import abstractmethod
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from formation_mj.control.reference import Reference
from formation_mj.registry import Registry
from formation_mj.scenario.errors import ScenarioError
from formation_mj.scenario.fields import (
    angle_keys,
    check_keys,
    get_angle,
    get_float,
    get_pose,
    get_str,
    get_vector,
    join,
    require_table,
    to_float,
    to_vector,
)

_BUILTIN_DESCRIPTIONS: dict[str, str] = {
    "velocity": "unicycle driven by speed profiles v(t), omega(t) from a start pose (seeds 001, 002)",
    "line": "straight line at constant speed from a start point along a heading",
    "circle": "circle at constant signed speed (negative = clockwise) (seed 002 tasks 1-2)",
    "sinusoid": "sine wave along a heading, amplitude and wavelength (seed 000's p_w(t))",
    "graph": "seed 004 path y = f(x) (line, cubic, semicircle), x_d = a sin(2 pi t / P), reversing",
    "arc": "arc of a circle swept at constant speed in a given time, then at rest",
    "waypoints": "C1 cubic Hermite (Catmull-Rom) through timed points, at rest at both ends",
}

PROFILE_TERMS: dict[str, str] = {
    "constant": "value",
    "ramp": "value + slope * max(0, t - t0)",
    "sine": "offset + amplitude * sin(2 pi freq_hz t + phase)",
    "rational": "a + t / (t + b) (seed 001's leader speed)",
    "piecewise": "piecewise constant or linear through (times, values)",
}

ARC_TURNS = 100  # an arc's sweep may wind this many turns (a circle run many times over)
# Below this speed [m/s] a path point counts as "at rest": the heading holds, omega = dv = 0.
_REST_SPEED = 1e-12

_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(5)
_GL_U, _GL_W = (_GL_NODES + 1.0) / 2.0, _GL_WEIGHTS / 2.0  # 5-point Gauss-Legendre on [0, 1]


def _e(theta: np.ndarray) -> np.ndarray:
    return np.stack([np.cos(theta), np.sin(theta)], axis=-1)


def _e_perp(theta: np.ndarray) -> np.ndarray:
    return np.stack([-np.sin(theta), np.cos(theta)], axis=-1)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1]


def _heading(d: np.ndarray) -> np.ndarray:
    return np.arctan2(d[..., 1], d[..., 0])


# ---------------------------------------------------------------------------------------------
# p, dp, ddp, dddp (n, 2) and the held heading (n,) or None: what a forward path's `_path` returns
PathArrays = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, "np.ndarray | None"]

# Forward paths: theta = atan2(dp), v = |dp| >= 0, omega = (dp x ddp) / |dp|^2.


class _ForwardPath(Reference):
    """A path driven forwards; subclasses give p and its first three derivatives."""

    @abstractmethod
    def _path(self, t: np.ndarray) -> PathArrays:
        """(p, dp, ddp, dddp) each (n, 2), and the heading to hold where at rest (n,) or None."""

    def _eval(self, t: np.ndarray) -> dict[str, np.ndarray]:
        p, dp, ddp, dddp, held = self._path(t)
        return _forward_kinematics(p, dp, ddp, dddp, held)


def _forward_kinematics(
    p: np.ndarray, dp: np.ndarray, ddp: np.ndarray, dddp: np.ndarray, held: np.ndarray | None = None
) -> dict[str, np.ndarray]:
    """Unicycle reference of a path driven forwards, from p and its derivatives (n, 2).

    dv = dp.ddp/|dp| and domega = d/dt[(dp x ddp)/|dp|^2] are exact. Where |dp| is below
    1e-12 m/s the robot is at rest: theta = `held`, and v = omega = dv = domega = 0.
    """
    speed = np.hypot(dp[:, 0], dp[:, 1])
    moving = speed > _REST_SPEED
    s = np.where(moving, speed, 1.0)  # a safe divisor; the results at rest are overwritten
    c1, d1 = _cross(dp, ddp), _dot(dp, ddp)
    omega = c1 / s**2
    domega = _cross(dp, dddp) / s**2 - 2.0 * c1 * d1 / s**4
    theta = _heading(dp)
    if held is not None:
        theta = np.where(moving, theta, held)
    zero = np.zeros_like(speed)
    return {
        "p": p, "dp": dp, "ddp": ddp, "theta": theta, "v": np.where(moving, speed, zero),
        "omega": np.where(moving, omega, zero), "dv": np.where(moving, d1 / s, zero),
        "domega": np.where(moving, domega, zero),
    }


class LineReference(_ForwardPath):
    """p(t) = start + speed t e(heading)."""

    def __init__(self, start: Sequence[float], heading: float, speed: float):
        self.start, self.heading, self.speed = np.asarray(start, dtype=float), heading, speed

    def _path(self, t: np.ndarray) -> PathArrays:
        e = np.array([math.cos(self.heading), math.sin(self.heading)])
        zero = np.zeros((t.size, 2))
        return self.start + self.speed * t[:, None] * e, np.tile(self.speed * e, (t.size, 1)), zero, zero, None


class CircleReference(_ForwardPath):
    """p(t) = center + R e(phi), phi = start_angle + speed t / R; speed < 0 runs clockwise."""

    def __init__(self, center: Sequence[float], radius: float, speed: float, start_angle: float):
        self.center, self.radius, self.speed = np.asarray(center, dtype=float), radius, speed
        self.start_angle = start_angle

    def _path(self, t: np.ndarray) -> PathArrays:
        rate = self.speed / self.radius
        phi = self.start_angle + rate * t
        e, n = _e(phi), _e_perp(phi)
        r = self.radius
        return self.center + r * e, r * rate * n, -r * rate**2 * e, -r * rate**3 * n, None


class SinusoidReference(_ForwardPath):
    """Along-axis s = speed t, lateral amplitude sin(2 pi s / wavelength), rotated by heading."""

    def __init__(self, start: Sequence[float], heading: float, speed: float, amplitude: float, wavelength: float):
        self.start, self.heading, self.speed = np.asarray(start, dtype=float), heading, speed
        self.amplitude, self.wavelength = amplitude, wavelength

    def _path(self, t: np.ndarray) -> PathArrays:
        k, u, a = 2.0 * math.pi / self.wavelength, self.speed, self.amplitude
        ks = k * u * t
        zero = np.zeros_like(t)
        local = (
            np.stack([u * t, a * np.sin(ks)], axis=1),
            np.stack([np.full_like(t, u), a * k * u * np.cos(ks)], axis=1),
            np.stack([zero, -a * (k * u) ** 2 * np.sin(ks)], axis=1),
            np.stack([zero, -a * (k * u) ** 3 * np.cos(ks)], axis=1),
        )
        c, s = math.cos(self.heading), math.sin(self.heading)
        r_t = np.array([[c, s], [-s, c]])  # row vectors times R(heading)^T
        p, dp, ddp, dddp = (q @ r_t for q in local)
        return self.start + p, dp, ddp, dddp, None


class ArcReference(_ForwardPath):
    """Sweep `sweep` rad of a circle at constant speed in `duration` s, then rest at the end."""

    def __init__(self, center: Sequence[float], radius: float, start_angle: float, sweep: float, duration: float):
        self.center, self.radius = np.asarray(center, dtype=float), radius
        self.start_angle, self.sweep, self.duration = start_angle, sweep, duration

    def _path(self, t: np.ndarray) -> PathArrays:
        moving = (t < self.duration)[:, None]
        rate = self.sweep / self.duration
        phi = self.start_angle + rate * np.minimum(t, self.duration)
        e, n = _e(phi), _e_perp(phi)
        r = self.radius
        end_heading = self.start_angle + self.sweep + math.copysign(math.pi / 2.0, self.sweep)
        held = np.full_like(t, end_heading)
        return (
            self.center + r * e, np.where(moving, r * rate * n, 0.0), np.where(moving, -r * rate**2 * e, 0.0),
            np.where(moving, -r * rate**3 * n, 0.0), held,
        )


class WaypointsReference(_ForwardPath):
    """C1 cubic Hermite through timed points with Catmull-Rom tangents and rest at both ends.

    Interior tangent m_i = (P_{i+1} - P_{i-1}) / (t_{i+1} - t_{i-1}); m_0 = m_N = 0. Before the
    first time and after the last the robot rests at the end points. At an instant of rest theta
    is the last defined heading: the limit of the direction of motion from the left (from the
    right before the first motion).
    """

    def __init__(self, points: np.ndarray, times: np.ndarray):
        self.points, self.times = np.asarray(points, dtype=float), np.asarray(times, dtype=float)
        m = np.zeros_like(self.points)
        m[1:-1] = (self.points[2:] - self.points[:-2]) / (self.times[2:] - self.times[:-2])[:, None]
        h = np.diff(self.times)[:, None]
        chord = np.diff(self.points, axis=0) / h
        # p(tau) = c0 + c1 tau + c2 tau^2 + c3 tau^3 on segment i, tau = t - t_i
        self._c = np.stack(
            [self.points[:-1], m[:-1], (3.0 * chord - 2.0 * m[:-1] - m[1:]) / h, (m[:-1] + m[1:] - 2.0 * chord) / h**2],
            axis=1,
        )
        self._m = m
        self._held = self._knot_headings()

    def _knot_headings(self) -> np.ndarray:
        """Last defined heading at each knot (the first motion's heading for knots before it)."""
        n_seg = len(self.times) - 1
        first = 0.0  # all points equal: nothing ever moves, face +x
        for c in self._c:
            nonzero = [d for d in (c[1], c[2], c[3]) if np.hypot(*d) > _REST_SPEED]
            if nonzero:
                first = float(_heading(nonzero[0]))
                break
        held = np.full(n_seg + 1, first)
        for i in range(n_seg):
            h = self.times[i + 1] - self.times[i]
            _, _, ddp, dddp = self._poly(np.array([i]), np.array([h]))
            held[i + 1] = _left_limit_heading(self._m[i + 1 : i + 2], ddp, dddp, held[i : i + 1])[0]
        return held

    def _poly(self, seg: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, ...]:
        c0, c1, c2, c3 = (self._c[seg, k] for k in range(4))
        tau = tau[:, None]
        return (
            c0 + tau * (c1 + tau * (c2 + tau * c3)), c1 + tau * (2.0 * c2 + 3.0 * tau * c3), 2.0 * c2 + 6.0 * tau * c3,
            6.0 * c3,
        )

    def _path(self, t: np.ndarray) -> PathArrays:
        times = self.times
        # t in (t_i, t_{i+1}] belongs to segment i, so a knot is reached from the left
        seg = np.clip(np.searchsorted(times, t, side="left") - 1, 0, len(times) - 2)
        tau = np.clip(t, times[0], times[-1]) - times[seg]
        p, dp, ddp, dddp = self._poly(seg, tau)
        at_knot = tau == times[seg + 1] - times[seg]
        dp = np.where(at_knot[:, None], self._m[seg + 1], dp)  # the exact tangent, free of round-off
        held = _left_limit_heading(dp, ddp, dddp, self._held[seg])
        before, after = t <= times[0], t >= times[-1]
        held = np.where(before, self._held[0], np.where(after, self._held[-1], held))
        p = np.where(before[:, None], self.points[0], np.where(after[:, None], self.points[-1], p))
        rest = (before | after)[:, None]
        return p, np.where(rest, 0.0, dp), np.where(rest, 0.0, ddp), np.where(rest, 0.0, dddp), held


def _left_limit_heading(dp: np.ndarray, ddp: np.ndarray, dddp: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """Heading approached from the left at a point where dp may vanish.

    Near a rest at t*, dp(t* - e) = -ddp e + dddp e^2 / 2, so the direction is that of dp, else
    -ddp, else dddp, else (a segment entirely at rest) `fallback`.
    """
    out = fallback.astype(float).copy()
    for d in (dddp, -ddp, dp):  # later candidates take precedence
        ok = np.hypot(d[:, 0], d[:, 1]) > _REST_SPEED
        out = np.where(ok, _heading(d), out)
    return out


# ---------------------------------------------------------------------------------------------
# Seed 004's reversing graph paths.


def _line_f(slope: float) -> Callable[[np.ndarray], tuple[np.ndarray, ...]]:
    def f(x: np.ndarray) -> tuple[np.ndarray, ...]:
        zero = np.zeros_like(x)
        return slope * x, np.full_like(x, slope), zero, zero

    return f


def _cubic_f(x: np.ndarray) -> tuple[np.ndarray, ...]:
    return x**3, 3.0 * x**2, 6.0 * x, np.full_like(x, 6.0)


def _semicircle_f(a_s: float, b_s: float, r_s: float) -> Callable[[np.ndarray], tuple[np.ndarray, ...]]:
    """Odd extension y = sgn(x) y+(|x|), y+ = sqrt(r_s^2 - (x - a_s)^2) + b_s (docs/models.md §6.2)."""

    def f(x: np.ndarray) -> tuple[np.ndarray, ...]:
        sgn, u = np.sign(x), np.abs(x) - a_s
        q = np.sqrt(r_s**2 - u**2)
        # y' and y''' are even, y and y'' odd; y'' jumps at x = 0 (sgn(0) = 0 there)
        return sgn * (q + b_s), -u / q, -sgn * r_s**2 / q**3, -3.0 * r_s**2 * u / q**5

    return f


class GraphReference(Reference):
    """Seed 004: y = f(x) with x_d = a sin(2 pi t / P); the robot reverses when x_d turns back.

    theta = atan f'(x) in (-pi/2, pi/2), v = x_dot sqrt(1 + f'^2) (= sgn(x_dot) |p_dot|),
    omega = f'' x_dot / (1 + f'^2): all smooth through the stops at x = +-a.
    """

    def __init__(
        self, f: Callable[[np.ndarray], tuple[np.ndarray, ...]], a: float, period: float, origin: Sequence[float]
    ):
        self.f, self.a, self.period, self.origin = f, a, period, np.asarray(origin, dtype=float)

    def _eval(self, t: np.ndarray) -> dict[str, np.ndarray]:
        w, a = 2.0 * math.pi / self.period, self.a
        sn, cs = np.sin(w * t), np.cos(w * t)
        x, xd, xdd = a * sn, a * w * cs, -a * w**2 * sn
        y, f1, f2, f3 = self.f(x)
        g = 1.0 + f1**2
        root = np.sqrt(g)
        return {
            "p": self.origin + np.stack([x, y], axis=1),
            "dp": np.stack([xd, f1 * xd], axis=1),
            "ddp": np.stack([xdd, f2 * xd**2 + f1 * xdd], axis=1),
            "theta": np.arctan(f1),
            "v": xd * root,
            "omega": f2 * xd / g,
            "dv": xdd * root + xd**2 * f1 * f2 / root,
            "domega": (f3 * xd**2 + f2 * xdd) / g - 2.0 * f1 * f2**2 * xd**2 / g**2,
        }


# ---------------------------------------------------------------------------------------------
# The velocity type: speed profiles v(t), omega(t) integrated along a unicycle.


@dataclass(frozen=True, eq=False)
class _Term:
    """One profile term: value(t), its rate and its integral from 0 to t, vectorised."""

    kind: str
    params: tuple[float, ...]
    times: np.ndarray | None = None
    values: np.ndarray | None = None

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(value, rate, integral over [0, t])."""
        k, p = self.kind, self.params
        if k == "constant":
            (c,) = p
            return np.full_like(t, c), np.zeros_like(t), c * t
        if k == "ramp":
            slope, t0, c = p
            run = np.maximum(0.0, t - t0)
            return c + slope * run, np.where(t >= t0, slope, 0.0), c * t + slope * (run**2 - max(0.0, -t0) ** 2) / 2
        if k == "sine":
            amp, freq, phase, offset = p
            w = 2.0 * math.pi * freq
            arg = w * t + phase
            return (
                offset + amp * np.sin(arg), amp * w * np.cos(arg),
                offset * t - amp / w * (np.cos(arg) - math.cos(phase)),
            )
        if k == "rational":
            a, b = p
            return a + t / (t + b), b / (t + b) ** 2, (a + 1.0) * t - b * np.log1p(t / b)
        return self._piecewise(t)

    def _piecewise(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        # piece k starts at times[k] with value values[k] and slope s[k]; before times[0] the
        # first value holds, after the last time the last value holds
        tk, vk = self.times, self.values
        assert tk is not None and vk is not None
        s = np.zeros_like(vk)
        if self.params[0] == 1.0:  # linear
            s[:-1] = np.diff(vk) / np.diff(tk)
        dt = np.diff(tk)
        big = np.concatenate([[0.0], np.cumsum(vk[:-1] * dt + s[:-1] * dt**2 / 2)])  # G(times[k])

        def antideriv(x: np.ndarray) -> np.ndarray:
            k = np.searchsorted(tk, x, side="right") - 1
            kk = np.maximum(k, 0)
            tau = x - tk[kk]
            return np.where(k < 0, vk[0] * (x - tk[0]), big[kk] + vk[kk] * tau + s[kk] * tau**2 / 2)

        k = np.searchsorted(tk, t, side="right") - 1
        kk = np.maximum(k, 0)
        before = k < 0
        value = np.where(before, vk[0], vk[kk] + s[kk] * (t - tk[kk]))
        rate = np.where(before, 0.0, s[kk])
        return value, rate, antideriv(t) - antideriv(np.zeros(1))

    def breakpoints(self) -> list[float]:
        """Times where the term or its rate jumps (quadrature knots must sit there)."""
        if self.kind == "ramp":
            return [self.params[1]]
        if self.kind == "piecewise":
            assert self.times is not None
            return list(self.times)
        return []

    def frequency(self) -> float:
        return self.params[1] if self.kind == "sine" else 0.0


@dataclass(frozen=True)
class Profile:
    """A speed profile: the sum of its terms."""

    terms: tuple[_Term, ...]

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(value, rate, integral from 0 to t) at times t (n,)."""
        total = [np.zeros_like(t) for _ in range(3)]
        for term in self.terms:
            total = [acc + part for acc, part in zip(total, term.evaluate(t), strict=True)]
        return total[0], total[1], total[2]

    def breakpoints(self) -> list[float]:
        return [b for term in self.terms for b in term.breakpoints()]

    def frequency(self) -> float:
        return max((term.frequency() for term in self.terms), default=0.0)


class VelocityReference(Reference):
    """A unicycle x' = v cos theta, y' = v sin theta, theta' = omega from `start`.

    theta is the closed-form integral of omega. The position is tabulated at knots every h
    (0.01 s, finer for fast sines, plus every profile breakpoint) by 5-point Gauss-Legendre
    quadrature of v e(theta) per interval, and a sample adds the same quadrature over the
    remainder from the knot below. The integrand is smooth between knots, so the error is far
    below 1e-12 m for |omega| h and 2 pi f h up to about 0.5. The table covers the scenario's
    duration and is extended when sampled beyond it.
    """

    def __init__(self, start: Sequence[float], v: Profile, omega: Profile, horizon: float = 10.0):
        self.start = tuple(float(s) for s in start)
        self.v, self.omega = v, omega
        f = max(v.frequency(), omega.frequency())
        self._h = 0.01 if f == 0.0 else min(0.01, 0.05 / f)
        self._breaks = np.array(sorted(set(v.breakpoints() + omega.breakpoints())), dtype=float)
        self._knots = np.zeros(1)
        self._xy = np.zeros((1, 2))
        self._extend(horizon)

    def _theta(self, t: np.ndarray) -> np.ndarray:
        return self.start[2] + self.omega.evaluate(t)[2]

    def _velocity(self, t: np.ndarray) -> np.ndarray:
        """v e(theta) at any array of times (..., ) -> (..., 2)."""
        shape = t.shape
        flat = t.ravel()
        v = self.v.evaluate(flat)[0]
        return (v[:, None] * _e(self._theta(flat))).reshape(*shape, 2)

    def _extend(self, t_max: float) -> None:
        if t_max <= self._knots[-1]:
            return
        end = max(t_max, 2.0 * self._knots[-1])
        n = math.ceil(end / self._h) + 1
        grid = np.arange(n + 1) * self._h
        breaks = self._breaks[(self._breaks > 0.0) & (self._breaks < grid[-1])]
        knots = np.unique(np.concatenate([grid, breaks]))
        a, b = knots[:-1], knots[1:]
        nodes = a[:, None] + (b - a)[:, None] * _GL_U
        step = (b - a)[:, None] * np.einsum("k,nkd->nd", _GL_W, self._velocity(nodes))
        self._knots = knots
        self._xy = np.concatenate([np.zeros((1, 2)), np.cumsum(step, axis=0)])

    def _position(self, t: np.ndarray) -> np.ndarray:
        self._extend(float(np.max(t, initial=0.0)))
        k = np.searchsorted(self._knots, t, side="right") - 1
        a = self._knots[k]
        nodes = a[:, None] + (t - a)[:, None] * _GL_U
        rest = (t - a)[:, None] * np.einsum("k,nkd->nd", _GL_W, self._velocity(nodes))
        return np.array(self.start[:2]) + self._xy[k] + rest

    def _eval(self, t: np.ndarray) -> dict[str, np.ndarray]:
        v, dv, _ = self.v.evaluate(t)
        w, dw, _ = self.omega.evaluate(t)
        theta = self._theta(t)
        e, n = _e(theta), _e_perp(theta)
        return {
            "p": self._position(t), "dp": v[:, None] * e, "ddp": dv[:, None] * e + (v * w)[:, None] * n,
            "theta": theta, "v": v, "omega": w, "dv": dv, "domega": dw,
        }

    def _rates(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.v.evaluate(t)[0], self.omega.evaluate(t)[0]


# ---------------------------------------------------------------------------------------------
# Parsing: one builder per type, every error with its key path.


def build_reference(
    spec: Mapping[str, Any],
    *,
    path: str = "reference",
    start_pose: tuple[float, float, float] | None = None,
    duration: float | None = None,
) -> Reference:
    """Build a reference from a scenario's `[reference]` table.

    Args:
        spec: the table (`type` plus that type's keys, see docs/references.md).
        path: the table's key path, for error messages.
        start_pose: the leader's initial pose (x, y, theta); the default start of `velocity`,
            `line` and `sinusoid` references.
        duration: the run's length; the `velocity` type precomputes its pose up to it.

    Raises:
        ScenarioError: for any malformed spec, naming the key path.
    """
    spec = require_table(spec, path)
    kind = REFERENCE_TYPES[get_str(spec, "type", path, choices=REFERENCE_TYPES.names())]
    if kind.plugin:
        return _build_registered(kind, spec, path, start_pose, duration)
    return kind.builder(spec, path, start_pose, duration)


def _build_velocity(spec: Mapping[str, Any], path: str, start_pose: Any, duration: float | None) -> Reference:
    check_keys(spec, ["type", *angle_keys("start"), "v", "omega"], path)
    start = get_pose(spec, "start", path, None)
    if start is None:
        if start_pose is None:
            raise ScenarioError(
                "missing required pose [x, y, theta] (no leader pose to default to)", join(path, "start")
            )
        start = tuple(float(s) for s in start_pose)
    profiles = []
    for key in ("v", "omega"):
        if key not in spec:
            raise ScenarioError("missing required profile (a number, a term table or an array)", join(path, key))
        profiles.append(parse_profile(spec[key], join(path, key)))
    return VelocityReference(start, profiles[0], profiles[1], horizon=duration if duration and duration > 0 else 10.0)


def _start_point(spec: Mapping[str, Any], path: str, start_pose: Any) -> tuple[tuple[float, ...], float]:
    """`start` [x, y] and `heading`, defaulting to the leader's start pose where one is given."""
    if start_pose is None:
        return get_vector(spec, "start", path, 2), get_angle(spec, "heading", path)
    xy = get_vector(spec, "start", path, 2, (float(start_pose[0]), float(start_pose[1])))
    return xy, get_angle(spec, "heading", path, float(start_pose[2]))


def _build_line(spec: Mapping[str, Any], path: str, start_pose: Any, duration: float | None) -> Reference:
    check_keys(spec, ["type", "start", *angle_keys("heading"), "speed"], path)
    start, heading = _start_point(spec, path, start_pose)
    return LineReference(start, heading, get_float(spec, "speed", path, positive=True))


def _build_circle(spec: Mapping[str, Any], path: str, start_pose: Any, duration: float | None) -> Reference:
    check_keys(spec, ["type", "center", "radius", "speed", *angle_keys("start_angle")], path)
    center = get_vector(spec, "center", path, 2)
    radius = get_float(spec, "radius", path, positive=True)
    speed = get_float(spec, "speed", path)
    if speed == 0.0:
        raise ScenarioError("expected a non-zero speed (negative runs clockwise)", join(path, "speed"))
    return CircleReference(center, radius, speed, get_angle(spec, "start_angle", path, 0.0))


def _build_sinusoid(spec: Mapping[str, Any], path: str, start_pose: Any, duration: float | None) -> Reference:
    check_keys(spec, ["type", "start", *angle_keys("heading"), "speed", "amplitude", "wavelength"], path)
    start, heading = _start_point(spec, path, start_pose)
    return SinusoidReference(
        start, heading, get_float(spec, "speed", path, positive=True), get_float(spec, "amplitude", path),
        get_float(spec, "wavelength", path, positive=True),
    )


_GRAPH_SHAPE_KEYS = {"line": ["slope"], "cubic": [], "semicircle": ["a_s", "b_s", "r_s"]}


def _build_graph(spec: Mapping[str, Any], path: str, start_pose: Any, duration: float | None) -> Reference:
    shape = get_str(spec, "shape", path, choices=list(_GRAPH_SHAPE_KEYS))
    check_keys(spec, ["type", "shape", "a", "period", "origin", *_GRAPH_SHAPE_KEYS[shape]], path)
    a = get_float(spec, "a", path, positive=True)
    period = get_float(spec, "period", path, positive=True)
    origin = get_vector(spec, "origin", path, 2, (0.0, 0.0))
    if shape == "line":
        f = _line_f(get_float(spec, "slope", path, 0.0))
    elif shape == "cubic":
        f = _cubic_f
    else:
        a_s = get_float(spec, "a_s", path, 0.57)
        b_s = get_float(spec, "b_s", path, -0.2)
        r_s = get_float(spec, "r_s", path, math.sqrt(0.3649), positive=True)
        if r_s <= abs(a_s):
            raise ScenarioError(f"expected r_s > |a_s| = {abs(a_s)} so the circle reaches x = 0", join(path, "r_s"))
        if abs(math.sqrt(r_s**2 - a_s**2) + b_s) > 1e-6:
            raise ScenarioError(
                f"the odd extension jumps at x = 0 unless sqrt(r_s^2 - a_s^2) + b_s = 0; expected b_s = "
                f"{-math.sqrt(r_s**2 - a_s**2):.6g}", join(path, "b_s"),
            )
        if a >= a_s + r_s:
            raise ScenarioError(f"expected a < a_s + r_s = {a_s + r_s:.6g} (the semicircle's end)", join(path, "a"))
        f = _semicircle_f(a_s, b_s, r_s)
    return GraphReference(f, a, period, origin)


def _build_arc(spec: Mapping[str, Any], path: str, start_pose: Any, duration: float | None) -> Reference:
    check_keys(spec, ["type", "center", "radius", *angle_keys("start_angle", "sweep"), "duration"], path)
    center = get_vector(spec, "center", path, 2)
    radius = get_float(spec, "radius", path, positive=True)
    start_angle = get_angle(spec, "start_angle", path, 0.0)
    sweep = get_angle(spec, "sweep", path, turns=ARC_TURNS)
    if sweep == 0.0:
        raise ScenarioError("expected a non-zero sweep (negative runs clockwise)", join(path, "sweep"))
    return ArcReference(center, radius, start_angle, sweep, get_float(spec, "duration", path, positive=True))


def _build_waypoints(spec: Mapping[str, Any], path: str, start_pose: Any, duration: float | None) -> Reference:
    check_keys(spec, ["type", "points", "times"], path)
    if "points" not in spec:
        raise ScenarioError("missing required array of [x, y] points", join(path, "points"))
    raw = spec["points"]
    key = join(path, "points")
    if not isinstance(raw, list | tuple):
        to_vector(raw, key)  # raises the standard "expected an array" message
    if len(raw) < 2:
        raise ScenarioError(f"expected at least 2 points, got {len(raw)}", key)
    points = np.array([to_vector(pt, join(key, i), 2) for i, pt in enumerate(raw)])
    times = _increasing(get_vector(spec, "times", path), join(path, "times"))
    if len(times) != len(points):
        raise ScenarioError(f"expected {len(points)} times (one per point), got {len(times)}", join(path, "times"))
    return WaypointsReference(points, times)


# ---------------------------------------------------------------------------------------------
# The registry of reference types: the built-in ones, then those plugins register.

ReferenceBuilder = Callable[..., Reference]
"""`builder(spec, *, path, start_pose, duration) -> Reference`: the arguments of `build_reference`."""


@dataclass(frozen=True)
class ReferenceType:
    """A type scenario files may name as `[reference] type = "<name>"`.

    A built-in builder is called positionally `(spec, path, start_pose, duration)`; a plugin's
    (`plugin=True`) with keywords, and its result is checked (`_build_registered`).
    """

    name: str
    builder: ReferenceBuilder
    description: str
    plugin: bool = False


REFERENCE_TYPES: Registry[ReferenceType] = Registry("reference type")
for _name, _builder in (("velocity", _build_velocity), ("line", _build_line), ("circle", _build_circle),
                        ("sinusoid", _build_sinusoid), ("graph", _build_graph), ("arc", _build_arc),
                        ("waypoints", _build_waypoints)):
    REFERENCE_TYPES.add(_name, ReferenceType(_name, _builder, _BUILTIN_DESCRIPTIONS[_name]))


class PathReference(_ForwardPath):
    """A reference from a path function, driven forwards (the way `line` and `circle` are).

    theta = atan2(dp), v = |dp|, omega, dv and domega follow exactly from the four derivatives
    (docs/references.md); where |dp| vanishes the robot is at rest facing `rest_heading`.

    Args:
        path: vectorised t (n,) -> (p, dp, ddp, dddp), each (n, 2): position [m] and its first
            three time derivatives, all analytic.
        rest_heading: heading while at rest [rad].
    """

    def __init__(self, path: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]],
                 rest_heading: float = 0.0):
        self.path, self.rest_heading = path, float(rest_heading)

    def _path(self, t: np.ndarray) -> PathArrays:
        p, dp, ddp, dddp = (np.broadcast_to(np.asarray(q, dtype=float), (t.size, 2)) for q in self.path(t))
        return p, dp, ddp, dddp, np.full(t.size, self.rest_heading)


def register_reference(name: str, builder: ReferenceBuilder, description: str) -> None:
    """Add a reference type that scenario files may then name as `[reference] type = "<name>"`.

    The builder is Python code from a plugin (`--plugin FILE.py` or an entry point); the scenario
    only names it and gives its keys as data. It is called as
    `builder(spec, path=..., start_pose=..., duration=...)` with the `[reference]` table, its key
    path (for `ScenarioError`s; `formation_mj.scenario.fields` reads keys with such messages),
    the leader's start pose (x, y, theta) or None, and the run's duration, and returns a
    `Reference` (e.g. a `PathReference`). It runs when the scenario is validated, so a bad key
    is an exit-status-2 error before anything runs.

    Raises:
        ValueError: the name is malformed or taken (registering the same builder and description
            again is a no-op), or the builder is not callable.
    """
    if not (isinstance(name, str) and name.isidentifier()):
        raise ValueError(f"reference type name must be an identifier, got {name!r}")
    if not callable(builder):
        raise ValueError(f"reference type {name!r}: the builder must be callable, got {type(builder).__name__}")
    existing = REFERENCE_TYPES.get(name)
    if existing is not None:
        if existing.plugin and existing.builder is builder and existing.description == description:
            return
        owner = f"registered by {getattr(existing.builder, '__module__', '?')}" if existing.plugin else "built in"
        raise ValueError(f"reference type {name!r} is already {owner}")
    REFERENCE_TYPES.add(name, ReferenceType(name, builder, str(description), plugin=True))


def _build_registered(
    rt: ReferenceType, spec: Mapping[str, Any], path: str, start_pose: Any, duration: float | None
) -> Reference:
    """Call a plugin's builder; anything it gets wrong is bad input naming the type and the key path."""
    kind = rt.name
    try:
        ref = rt.builder(spec, path=path, start_pose=start_pose, duration=duration)
    except ScenarioError:
        raise
    except Exception as exc:  # a plugin's bug is still bad input, reported without a traceback
        raise ScenarioError(f"reference type {kind!r}: the builder raised {type(exc).__name__}: {exc}", path) from None
    if not isinstance(ref, Reference):
        raise ScenarioError(f"reference type {kind!r}: the builder returned {type(ref).__name__}, not a Reference",
                            path)
    try:
        s = ref.sample_many(np.zeros(1))
    except Exception as exc:
        raise ScenarioError(f"reference type {kind!r}: sampling at t = 0 raised {type(exc).__name__}: {exc}",
                            path) from None
    for key, shape in (("p", (1, 2)), ("dp", (1, 2)), ("ddp", (1, 2)), ("theta", (1,)), ("v", (1,)),
                       ("omega", (1,)), ("dv", (1,)), ("domega", (1,))):
        value = np.asarray(s.get(key))
        if value.shape != shape or not np.all(np.isfinite(value)):
            raise ScenarioError(f"reference type {kind!r}: its sample at t = 0 has {key} = {value.tolist()}, "
                                f"expected finite numbers of shape {shape}", path)
    return ref


def _increasing(values: Sequence[float], path: str) -> np.ndarray:
    for i in range(1, len(values)):
        if values[i] <= values[i - 1]:
            raise ScenarioError(f"expected increasing times, got {values[i]} after {values[i - 1]}", join(path, i))
    return np.array(values, dtype=float)


def parse_profile(value: Any, path: str) -> Profile:
    """A speed profile: a number, a term table, or an array of numbers and term tables (summed)."""
    items = value if isinstance(value, list | tuple) else [value]
    if isinstance(value, list | tuple) and not value:
        raise ScenarioError("expected at least one term", path)
    terms = []
    for i, item in enumerate(items):
        where = join(path, i) if isinstance(value, list | tuple) else path
        if isinstance(item, Mapping):
            terms.append(_parse_term(item, where))
            continue
        try:
            terms.append(_Term("constant", (to_float(item, where),)))
        except ScenarioError as err:
            raise ScenarioError(err.message.replace("a number", "a number or a term table", 1), where) from None
    return Profile(tuple(terms))


def _parse_term(table: Mapping[str, Any], path: str) -> _Term:
    kind = get_str(table, "type", path, choices=list(PROFILE_TERMS))
    if kind == "constant":
        check_keys(table, ["type", "value"], path)
        return _Term(kind, (get_float(table, "value", path),))
    if kind == "ramp":
        check_keys(table, ["type", "slope", "t0", "value"], path)
        slope, t0 = get_float(table, "slope", path), get_float(table, "t0", path, 0.0)
        return _Term(kind, (slope, t0, get_float(table, "value", path, 0.0)))
    if kind == "sine":
        check_keys(table, ["type", "amplitude", "freq_hz", "period", *angle_keys("phase"), "offset"], path)
        amplitude = get_float(table, "amplitude", path)
        if "freq_hz" in table and "period" in table:
            raise ScenarioError("give either freq_hz or period, not both", join(path, "period"))
        if "period" in table:
            freq = 1.0 / get_float(table, "period", path, positive=True)
        elif "freq_hz" in table:
            freq = get_float(table, "freq_hz", path, positive=True)
        else:
            raise ScenarioError("missing required number (freq_hz, or give period)", join(path, "freq_hz"))
        phase, offset = get_angle(table, "phase", path, 0.0), get_float(table, "offset", path, 0.0)
        return _Term(kind, (amplitude, freq, phase, offset))
    if kind == "rational":
        check_keys(table, ["type", "a", "b"], path)
        return _Term(kind, (get_float(table, "a", path), get_float(table, "b", path, positive=True)))
    check_keys(table, ["type", "times", "values", "interpolation"], path)
    linear = get_str(table, "interpolation", path, "constant", choices=["constant", "linear"]) == "linear"
    times = _increasing(get_vector(table, "times", path), join(path, "times"))
    values = np.array(get_vector(table, "values", path), dtype=float)
    if len(times) < (2 if linear else 1):
        raise ScenarioError(f"expected at least {2 if linear else 1} times, got {len(times)}", join(path, "times"))
    if len(values) != len(times):
        raise ScenarioError(f"expected {len(times)} values (one per time), got {len(values)}", join(path, "values"))
    return _Term(kind, (1.0 if linear else 0.0,), times, values)
