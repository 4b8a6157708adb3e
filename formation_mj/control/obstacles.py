"""Seed 000's obstacle-avoidance planner: distance function, avoidance function and its gradient,
modified error and desired heading (eqs. 6-14), and the reference freeze of hypothesis 2.

Typos of the seed fixed as in docs/models.md §2.2: the obstacle position is (x_z, y_z); the
gradient's middle case is r_c < D < r_b; hypothesis 3 uses a backward difference. With shape
parameters phi_x, phi_y != 1 the chain rule adds a factor 1/phi^2 that the paper (phi = 1) hides.
A box is replaced by its circumscribed disc. The radii are margins over obstacle + body radius or,
with `radii = "absolute"`, the paper's r_c and r_b; `check_radii` rejects an r_c inside the
footprints at load. Derivations: docs/seed000.md §1.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from formation_mj.control.base import Obstacle, ReferenceSample
from formation_mj.control.gains import any_number, choice, positive
from formation_mj.params import RobotParams

# D is clamped here (in units of r_c) so the gradient stays finite inside a collision.
COLLISION_CLAMP = 1.01


@dataclass(frozen=True)
class AvoidanceDisc:
    """One obstacle as the avoidance function sees it.

    Attributes:
        center: (2,) obstacle centre (x_z, y_z) [m].
        r_c: collision radius [m].
        r_b: detection radius [m], r_b > r_c > 0.
    """

    center: np.ndarray
    r_c: float
    r_b: float

    def __post_init__(self) -> None:
        if not self.r_b > self.r_c > 0.0:
            raise ValueError(f"need r_b > r_c > 0, got r_b={self.r_b}, r_c={self.r_c}")


def obstacle_radius(obstacle: Obstacle) -> float:
    """The obstacle's own radius: a disc's radius, a box's circumscribed radius hypot(h_x, h_y)."""
    if obstacle.shape == "box":
        return float(np.hypot(*obstacle.half_size))
    return float(obstacle.radius)


RADII_MODES = ("margin", "absolute")


def _radii_mode(gains: Mapping[str, Any]) -> str:
    mode = gains.get("radii", "margin")
    if mode not in RADII_MODES:
        raise ValueError(f"radii must be one of {', '.join(RADII_MODES)}, not {mode!r}")
    return mode


def collision_radius(obstacle: Obstacle, params: RobotParams, gains: Mapping[str, Any]) -> float:
    """The collision radius r_c of eq. 7 for one obstacle [m].

    `gains["radii"]` = "margin" (default): r_c = obstacle radius + robot body radius + `gains["r_c"]`;
    "absolute": r_c = `gains["r_c"]`, the same for every obstacle as in the paper.
    """
    if _radii_mode(gains) == "absolute":
        return float(gains["r_c"])
    return obstacle_radius(obstacle) + params.body_radius + float(gains["r_c"])


def detection_radius(obstacle: Obstacle, params: RobotParams, gains: Mapping[str, Any]) -> float:
    """The detection radius r_b [m]: r_c + `gains["r_b"]` ("margin"), or `gains["r_b"]` ("absolute")."""
    if _radii_mode(gains) == "absolute":
        return float(gains["r_b"])
    return collision_radius(obstacle, params, gains) + float(gains["r_b"])


# Gain ranges of the obstacle function (shared by every law that uses it).
OBSTACLE_GAIN_RANGES = {
    "radii": choice("margin", "absolute", why="how r_c and r_b are measured"),
    "r_c": any_number("collision radius (radii = absolute) or margin over the footprints (margin, may be "
                      "negative); the law's check keeps r_b > r_c > 0 and r_c outside the footprints"),
    "r_b": positive("detection radius (absolute) or its margin beyond r_c (margin): r_b > r_c in both"),
    "phi_x": positive("shaping gain of the avoidance direction"),
    "phi_y": positive("shaping gain of the avoidance direction"),
}


def check_radii(obstacles: Sequence[Obstacle], params: RobotParams, gains: Mapping[str, Any]) -> None:
    """Reject radii that let the robot touch an obstacle: need r_c >= obstacle radius + body radius
    (the centre is kept outside r_c, so only then do the footprints stay apart) and r_b > r_c.

    Raises:
        ValueError: naming the obstacle and the numbers.
    """
    mode = _radii_mode(gains)
    for o in obstacles:
        r_c, r_b = collision_radius(o, params, gains), detection_radius(o, params, gains)
        need = obstacle_radius(o) + params.body_radius
        if r_c < need:
            raise ValueError(
                f"obstacle {o.name!r}: collision radius r_c = {r_c:.3f} m ({mode}) is less than obstacle radius "
                f"{obstacle_radius(o):.3f} m + robot body radius {params.body_radius:.3f} m = {need:.3f} m; "
                f"the robot could touch it (raise r_c to at least {need:.3f} m)"
            )
        if not r_b > r_c:
            raise ValueError(f"obstacle {o.name!r}: detection radius r_b = {r_b:.3f} m ({mode}) must exceed "
                             f"r_c = {r_c:.3f} m")


def avoidance_discs(
    obstacles: Sequence[Obstacle], params: RobotParams, gains: Mapping[str, Any], extra: float = 0.0
) -> tuple[AvoidanceDisc, ...]:
    """The obstacles of a scene as avoidance discs; `extra` enlarges both radii (a look-ahead offset)."""
    return tuple(
        AvoidanceDisc(
            np.asarray(o.center, float)[:2],
            collision_radius(o, params, gains) + extra,
            detection_radius(o, params, gains) + extra,
        )
        for o in obstacles
    )


def distance(position: np.ndarray, center: np.ndarray, phi: tuple[float, float] = (1.0, 1.0)) -> float:
    """Eq. 6: D = sqrt(((x - x_z)/phi_x)^2 + ((y - y_z)/phi_y)^2)."""
    return float(np.hypot((position[0] - center[0]) / phi[0], (position[1] - center[1]) / phi[1]))


def avoidance_value(dist: float, r_b: float, r_c: float) -> float:
    """Eq. 7: f = (min{0, (D^2 - r_b^2)/(D^2 - r_c^2)})^2, with D clamped to 1.01 r_c."""
    d2 = max(dist, COLLISION_CLAMP * r_c) ** 2
    return min(0.0, (d2 - r_b**2) / (d2 - r_c**2)) ** 2


def avoidance_gradient(
    position: np.ndarray, disc: AvoidanceDisc, phi: tuple[float, float] = (1.0, 1.0)
) -> tuple[np.ndarray, bool]:
    """Eq. 8: grad f at `position`, and whether D < r_c (a collision); D_eff = max(D, 1.01 r_c).

    grad f = 4 (r_b^2 - r_c^2)(D^2 - r_b^2)/(D^2 - r_c^2)^3 ((x - x_z)/phi_x^2, (y - y_z)/phi_y^2)
    inside the band r_c < D < r_b, zero outside it. In the band it points toward the obstacle.
    """
    dist = distance(position, disc.center, phi)
    if dist >= disc.r_b:
        return np.zeros(2), False
    collided = dist < disc.r_c
    d2 = max(dist, COLLISION_CLAMP * disc.r_c) ** 2
    scale = 4.0 * (disc.r_b**2 - disc.r_c**2) * (d2 - disc.r_b**2) / (d2 - disc.r_c**2) ** 3
    rel = np.asarray(position[:2], float) - disc.center
    if 0.0 < dist < COLLISION_CLAMP * disc.r_c:
        # Evaluate on the clamped circle D_eff so the push keeps its direction and a finite size.
        rel = rel * (COLLISION_CLAMP * disc.r_c / dist)
    return scale * rel / np.array([phi[0] ** 2, phi[1] ** 2]), collided


def avoidance_hessian(
    position: np.ndarray, disc: AvoidanceDisc, phi: tuple[float, float] = (1.0, 1.0)
) -> np.ndarray:
    """(2, 2) Hessian of eq. 7, for laws that need d(grad f)/dt = H dp/dt (zero outside the band).

    With grad f = k(D^2) W r, W = diag(phi)^-2, r = p - p_z, k = 4 (r_b^2 - r_c^2)(D^2 - r_b^2)/(D^2 - r_c^2)^3:
    H = k W + 2 k'(D^2) (W r)(W r)^T, k' = 4 (r_b^2 - r_c^2)(3 r_b^2 - 2 D^2 - r_c^2)/(D^2 - r_c^2)^4.
    Inside a collision it is evaluated on the clamped circle D = 1.01 r_c.
    """
    dist = distance(position, disc.center, phi)
    if dist >= disc.r_b:
        return np.zeros((2, 2))
    rel = np.asarray(position[:2], float) - disc.center
    if 0.0 < dist < COLLISION_CLAMP * disc.r_c:
        rel = rel * (COLLISION_CLAMP * disc.r_c / dist)
    d2 = max(dist, COLLISION_CLAMP * disc.r_c) ** 2
    span = disc.r_b**2 - disc.r_c**2
    k = 4.0 * span * (d2 - disc.r_b**2) / (d2 - disc.r_c**2) ** 3
    dk = 4.0 * span * (3.0 * disc.r_b**2 - 2.0 * d2 - disc.r_c**2) / (d2 - disc.r_c**2) ** 4
    w = 1.0 / np.array([phi[0] ** 2, phi[1] ** 2])
    wr = w * rel
    return k * np.diag(w) + 2.0 * dk * np.outer(wr, wr)


def total_gradient(
    position: np.ndarray, discs: Sequence[AvoidanceDisc], phi: tuple[float, float] = (1.0, 1.0)
) -> tuple[np.ndarray, bool]:
    """Sum of eq. 8 over the obstacles, and whether any of them is in collision."""
    grad, hit = np.zeros(2), False
    for disc in discs:
        g, c = avoidance_gradient(position, disc, phi)
        grad += g
        hit = hit or c
    return grad, hit


def total_hessian(
    position: np.ndarray, discs: Sequence[AvoidanceDisc], phi: tuple[float, float] = (1.0, 1.0)
) -> np.ndarray:
    """Sum of `avoidance_hessian` over the obstacles."""
    out = np.zeros((2, 2))
    for disc in discs:
        out += avoidance_hessian(position, disc, phi)
    return out


def modified_error(
    position: np.ndarray, reference: np.ndarray, discs: Sequence[AvoidanceDisc], phi: tuple[float, float] = (1.0, 1.0)
) -> tuple[np.ndarray, bool]:
    """Eq. 9: E' = E + grad f with E = p - p_w; and the collision flag."""
    grad, hit = total_gradient(position, discs, phi)
    return np.asarray(position[:2], float) - np.asarray(reference[:2], float) + grad, hit


def desired_heading(e_mod: np.ndarray) -> float | np.ndarray:
    """Eq. 10: beta_w = atan2(-E'_y, -E'_x), the direction that reduces E', of one E' (2,) or of (n, 2) rows."""
    return np.arctan2(-e_mod[..., 1], -e_mod[..., 0])


def in_band(position: np.ndarray, discs: Sequence[AvoidanceDisc], phi: tuple[float, float] = (1.0, 1.0)) -> bool:
    """True while `position` is inside some detection radius (D < r_b; a collision counts too)."""
    return any(distance(position, d.center, phi) < d.r_b for d in discs)


class HeadingRateEstimator:
    """Hypothesis 3: beta*_w = (E'_x dE'_y - E'_y dE'_x) / |E'|^2 with dE' a backward difference.

    The difference spans the newest sample and the oldest one at most `window` seconds old,
    which smooths the estimate without looking ahead (the paper's eq. 13 is non-causal).
    """

    def __init__(self, window: float):
        self.window = float(window)
        self._hist: deque[tuple[float, np.ndarray]] = deque()

    def update(self, t: float, e_mod: np.ndarray) -> float:
        """Add E'(t); return the estimate (0 until two samples are held or when |E'| = 0)."""
        self._hist.append((t, np.array(e_mod[:2], float)))
        while len(self._hist) > 2 and t - self._hist[1][0] >= self.window:
            self._hist.popleft()
        t0, e0 = self._hist[0]
        l2 = float(e_mod[0] ** 2 + e_mod[1] ** 2)
        if t <= t0 or l2 == 0.0:
            return 0.0
        de = (np.asarray(e_mod[:2]) - e0) / (t - t0)
        return float((e_mod[0] * de[1] - e_mod[1] * de[0]) / l2)


def first_clear_time(
    reference: Callable[[float], ReferenceSample],
    tau: float,
    discs: Sequence[AvoidanceDisc],
    phi: tuple[float, float] = (1.0, 1.0),
    *,
    margin: float,
    horizon: float,
    step: float,
) -> float:
    """The first reference time >= tau whose point lies at D >= r_b + margin from every disc.

    Returns `tau` itself when no such time lies within `horizon` (then the freeze is literal).
    """
    for k in range(int(np.ceil(horizon / step)) + 1):
        s = tau + k * step
        p = reference(s).p
        if all(distance(p, d.center, phi) >= d.r_b + margin for d in discs):
            return s
    return tau


class ReferenceFreeze:
    """Hypothesis 2 for one robot: its own reference clock tau, stopped while it is in a band.

    On entering a band the clock moves to `first_clear_time` (when `skip_occluded`), so the
    frozen reference point lies beyond the obstacle; the literal freeze at the entry point
    deadlocks whenever the reference path crosses the band (docs/seed000.md §1.4). While the
    robot stays in the band tau is constant (the reference is frozen, dp_w = 0); after it
    leaves, tau advances with time again.
    """

    def __init__(
        self,
        discs: Sequence[AvoidanceDisc],
        phi: tuple[float, float] = (1.0, 1.0),
        *,
        tau0: float = 0.0,
        skip_occluded: bool = True,
        exit_margin: float = 0.1,
        horizon: float = 60.0,
        search_step: float = 0.05,
    ):
        self.discs = tuple(discs)
        self.phi = phi
        self.tau = float(tau0)
        self.frozen = False
        self.skip_occluded = skip_occluded
        self.exit_margin = exit_margin
        self.horizon = horizon
        self.search_step = search_step

    def in_band(self, position: np.ndarray) -> bool:
        """True while `position` is inside some detection radius."""
        return in_band(position, self.discs, self.phi)

    def update(self, position: np.ndarray, dt: float, reference: Callable[[float], ReferenceSample] | None) -> float:
        """The reference time to use at this step; the clock then advances by dt unless frozen."""
        inside = self.in_band(position)
        if inside and not self.frozen and self.skip_occluded and reference is not None:
            self.tau = first_clear_time(
                reference, self.tau, self.discs, self.phi,
                margin=self.exit_margin, horizon=self.horizon, step=self.search_step,
            )
        self.frozen = inside
        tau = self.tau
        if not inside:
            self.tau += dt
        return tau
