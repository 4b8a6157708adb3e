"""Gaussian RBF network with projection and σ-modification updates (seed 003 eqs. 12-13, 19-20;
Tee & Ge 2006 for the σ-modification; projection after Ioannou & Sun 1996 §8.5).

The network is f̂(X) = Ŵᵀ φ(X), φ_j(X) = exp(-‖X - c_j‖² / σ_j²), with Ŵ of shape
(n_nodes, n_out). Updates are explicit Euler steps of the continuous laws; after each step the
weights are put back on the constraint set, so the discrete update keeps the bound too.

On arrays: an `RBFNetwork` also holds one network per row of a block of robots ((n, n_nodes, n_in)
centres, (n, n_nodes, n_out) weights, gains (n,)), every operation row by row and, to the last bit,
each robot's own; `VelocityNetworks` keeps a block's rows of one node count in one such network.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from formation_mj.control.geometry import matvec


def grid_centres(lows: Sequence[float], highs: Sequence[float], counts: Sequence[int]) -> np.ndarray:
    """Centres on a regular grid over the box [lows, highs], shape (prod(counts), len(counts))."""
    axes = [np.linspace(lo, hi, n) for lo, hi, n in zip(lows, highs, counts, strict=True)]
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.stack([m.ravel() for m in mesh], axis=1)


def _per_matrix(x: float | np.ndarray) -> np.ndarray:
    """A float, or (n,) values one per row, against (..., n_nodes, n_out) weights."""
    return np.asarray(x, float)[..., None, None]


def _sum(m: np.ndarray) -> np.ndarray:
    """Σ of the entries of one matrix, or of each row's (a contiguous pairwise sum, as `np.sum` of one)."""
    return np.sum(m.reshape(*m.shape[:-2], -1), axis=-1)


def frobenius_norm(W: np.ndarray) -> np.ndarray:
    """‖Ŵ‖_F of one (n_nodes, n_out) matrix (0-d), or of each row's of (n, n_nodes, n_out): (n,).

    A stacked 1 x m @ m x 1 product is one BLAS dot per row, as `np.linalg.norm` of one matrix.
    """
    flat = np.ascontiguousarray(W).reshape(*W.shape[:-2], 1, -1)
    return np.sqrt((flat @ np.swapaxes(flat, -1, -2))[..., 0, 0])


def project_frobenius_rate(W: np.ndarray, W_dot: np.ndarray, w_max: float | np.ndarray) -> np.ndarray:
    """Proj(Ŵ̇): on the boundary ‖Ŵ‖_F ≥ w_max, drop the outward radial part of the rate."""
    norm2, outward = _sum(W * W), _sum(W * W_dot)
    w_max = np.asarray(w_max, float)
    on = (norm2 >= w_max * w_max) & (outward > 0.0)
    if not on.any():  # inside the ball, the common case
        return W_dot
    scale = np.where(on, outward, 0.0) / np.where(on, norm2, 1.0)
    return np.where(on[..., None, None], W_dot - scale[..., None, None] * W, W_dot)


def clip_frobenius(W: np.ndarray, w_max: float | np.ndarray) -> np.ndarray:
    """Radial projection of Ŵ onto the ball ‖Ŵ‖_F ≤ w_max."""
    norm, w_max = frobenius_norm(W), np.asarray(w_max, float)
    over = norm > w_max
    if not over.any():
        return W
    factor = np.where(over, w_max, 1.0) / np.where(over, norm, 1.0)
    return np.where(over[..., None, None], W * factor[..., None, None], W)


class RBFNetwork:
    """Gaussian RBF network f̂(X) = Ŵᵀ φ(X), or one per row of a block.

    Args:
        centres: (n_nodes, n_in) node centres c_j (rows: (n, n_nodes, n_in)).
        widths: σ_j, a scalar or (n_nodes,) (rows: (n, n_nodes)).
        n_out: number of outputs p.
    """

    def __init__(self, centres: np.ndarray, widths: float | np.ndarray, n_out: int):
        self.centres = np.atleast_2d(np.asarray(centres, float))
        self.widths = np.broadcast_to(np.asarray(widths, float), self.centres.shape[:-1]).copy()
        self.W = np.zeros((*self.centres.shape[:-1], n_out))

    @property
    def n_nodes(self) -> int:
        return self.centres.shape[-2]

    @property
    def norm(self) -> float | np.ndarray:
        """‖Ŵ‖_F (rows: (n,))."""
        norm = frobenius_norm(self.W)
        return float(norm) if norm.ndim == 0 else norm

    def features(self, X: np.ndarray) -> np.ndarray:
        """φ(X), shape (n_nodes,) (rows: X (n, n_in), (n, n_nodes))."""
        d2 = np.sum((self.centres - np.asarray(X, float)[..., None, :]) ** 2, axis=-1)
        return np.exp(-d2 / self.widths**2)

    def output(self, phi: np.ndarray) -> np.ndarray:
        """Ŵᵀ φ, shape (n_out,) (rows: (n, n_out))."""
        return matvec(np.swapaxes(self.W, -1, -2), phi)

    def update_projection(self, phi: np.ndarray, r: np.ndarray, gamma: float | np.ndarray, w_max: float | np.ndarray,
                          dt: float | np.ndarray, where: np.ndarray | None = None) -> None:
        """One Euler step of Ŵ̇ = Proj(Γ φ rᵀ) on ‖Ŵ‖_F ≤ w_max (seed 003 eq. 19); rows: only those `where`."""
        rate = project_frobenius_rate(self.W, _per_matrix(gamma) * _outer(phi, r), w_max)
        stepped = clip_frobenius(self.W + _per_matrix(dt) * rate, w_max)
        self.W = stepped if where is None or where.all() else np.where(where[..., None, None], stepped, self.W)

    def update_sigma(self, phi: np.ndarray, r: np.ndarray, gamma: float | np.ndarray, sigma: float | np.ndarray,
                     dt: float | np.ndarray) -> None:
        """One Euler step of Ŵ̇ = Γ (φ rᵀ - σ Ŵ), the σ-modification of Tee & Ge 2006."""
        rate_gain = np.asarray(dt, float) * gamma  # (dt Γ) first, as one robot's floats multiplied
        self.W = self.W + _per_matrix(rate_gain) * (_outer(phi, r) - _per_matrix(sigma) * self.W)


def _outer(phi: np.ndarray, r: np.ndarray) -> np.ndarray:
    """φ rᵀ (rows: each row's), `np.outer`'s products."""
    return phi[..., :, None] * r[..., None, :]


def update_box(a: np.ndarray, rate: np.ndarray, a_max: float | np.ndarray, dt: float | np.ndarray) -> np.ndarray:
    """One Euler step of â̇ = Proj(rate) on the box [0, a_max] (seed 003 eq. 20)."""
    return np.clip(a + dt * rate, 0.0, a_max)


def velocity_network(gains: Mapping[str, Any]) -> RBFNetwork:
    """The seed 003 laws' network: an n x n grid over the body velocity (v, omega) in
    [-nn_v_range, nn_v_range] x [-nn_w_range, nn_w_range], Gaussian width nn_sigma, two outputs."""
    n = int(gains["nn_grid"])
    vr, wr = float(gains["nn_v_range"]), float(gains["nn_w_range"])
    return RBFNetwork(grid_centres((-vr, -wr), (vr, wr), (n, n)), gains["nn_sigma"], n_out=2)


class VelocityNetworks:
    """The `velocity_network`s of a block of robots, one per row (`gains[j]`, robot j's gains).

    Rows of one node count share one `RBFNetwork` of rows, so a block runs one array pass per node
    count; features are given per part (a list), everything else as (n, ...) rows.
    """

    def __init__(self, gains: Sequence[Mapping[str, Any]]):
        nets = [velocity_network(g) for g in gains]
        counts = [net.n_nodes for net in nets]
        self.n = len(nets)
        self.parts: list[tuple[slice | np.ndarray, RBFNetwork]] = []
        for count in dict.fromkeys(counts):
            rows = [j for j, c in enumerate(counts) if c == count]
            part = RBFNetwork(np.stack([nets[j].centres for j in rows]), np.stack([nets[j].widths for j in rows]), 2)
            self.parts.append((slice(None) if len(rows) == self.n else np.array(rows), part))

    def reset(self) -> None:
        """Ŵ = 0 in every row."""
        for _, net in self.parts:
            net.W = np.zeros_like(net.W)

    def features(self, X: np.ndarray) -> list[np.ndarray]:
        """φ(X) of each part, (m, n_nodes), from the rows' inputs X (n, 2)."""
        return [net.features(X[rows]) for rows, net in self.parts]

    def output(self, phi: list[np.ndarray]) -> np.ndarray:
        """Ŵᵀ φ of every row, (n, 2)."""
        if len(self.parts) == 1:
            return self.parts[0][1].output(phi[0])
        out = np.empty((self.n, 2))
        for (rows, net), p in zip(self.parts, phi, strict=True):
            out[rows] = net.output(p)
        return out

    def update_projection(self, phi: list[np.ndarray], r: np.ndarray, gamma: np.ndarray, w_max: np.ndarray,
                          dt: np.ndarray, where: np.ndarray) -> None:
        """`RBFNetwork.update_projection` of the rows `where`, each with its (n,) gains."""
        for (rows, net), p in zip(self.parts, phi, strict=True):
            net.update_projection(p, r[rows], gamma[rows], w_max[rows], dt[rows], where[rows])

    def update_sigma(self, phi: list[np.ndarray], r: np.ndarray, gamma: np.ndarray, sigma: np.ndarray,
                     dt: np.ndarray) -> None:
        """`RBFNetwork.update_sigma` of every row, each with its (n,) gains."""
        for (rows, net), p in zip(self.parts, phi, strict=True):
            net.update_sigma(p, r[rows], gamma[rows], sigma[rows], dt[rows])

    @property
    def norm(self) -> np.ndarray:
        """(n,) ‖Ŵ‖_F of each row."""
        if len(self.parts) == 1:
            return np.asarray(self.parts[0][1].norm)
        out = np.empty(self.n)
        for rows, net in self.parts:
            out[rows] = net.norm
        return out
