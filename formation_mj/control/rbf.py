"""RBF-network switching gain of seed 000 eqs. 21-24 (docs/models.md §1.6; after Asif, Khan & Cai 2014).

One network per sliding channel i with the channel's sliding variable U_i as its only input:
b_ij = exp(-(U_i - a_ij)^2 / (2 lambda^2)) (the seed lost the minus sign and the square),
sigma_i = C_i^T B_i, and the adaptive law dC_i/dt = varsigma B_i |U_i|, which can only grow.
Two additions, both off by default or documented in docs/seed000.md §2.3: a projection
0 <= c_ij <= c_max that bounds the weights, and an optional leakage -varsigma_l C_i.
On arrays: one row of networks per robot, every operation row by row.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


class RBFSwitchingGain:
    """Per-robot, per-channel Gaussian RBF networks whose output is the switching gain sigma.

    Args (one entry per robot row; the rows share the number of nodes):
        n_channels: number of sliding variables.
        centres: (n, n_nodes) node centres a_ij, shared by a robot's channels.
        width: (n,) expansion constants lambda > 0.
        rate: (n,) adaptation rates varsigma > 0.
        initial_weight: (n,) C_i(0), every weight of the row.
        weight_bound: (n,) c_max, the projection bound of the row's weights (np.inf for none).
        leakage: (n,) varsigma_l >= 0 of the optional leakage term.
    """

    def __init__(
        self,
        n_channels: int,
        centres: Sequence[Sequence[float]],
        width: Sequence[float],
        rate: Sequence[float],
        initial_weight: Sequence[float],
        weight_bound: Sequence[float],
        leakage: Sequence[float],
    ):
        widths, rates, leaks = (np.asarray(x, float) for x in (width, rate, leakage))
        if np.any(widths <= 0.0) or np.any(rates <= 0.0) or np.any(leaks < 0.0):
            raise ValueError(f"need width > 0, rate > 0, leakage >= 0; got {widths}, {rates}, {leaks}")
        self.centres = np.asarray(centres, float)[:, None, :]
        # 2 lambda^2 with a float's ** (libm's pow), as one robot's network computed it
        self._two_width_sq = np.array([2.0 * float(w) ** 2 for w in widths])[:, None, None]
        self.rate = rates[:, None, None]
        self.weight_bound = np.asarray(weight_bound, float)[:, None, None]
        self.leakage = leaks[:, None, None]
        n, nodes = self.centres.shape[0], self.centres.shape[2]
        self.weights = np.repeat(np.asarray(initial_weight, float)[:, None, None], n_channels * nodes, axis=2)
        self.weights = self.weights.reshape(n, n_channels, nodes)

    def basis(self, surface: np.ndarray) -> np.ndarray:
        """B: (n, n_channels, n_nodes) Gaussian activations of the sliding variables (n, n_channels)."""
        u = np.asarray(surface, float)[:, :, None]
        return np.exp(-((u - self.centres) ** 2) / self._two_width_sq)

    def gain(self, surface: np.ndarray) -> np.ndarray:
        """sigma: (n, n_channels) switching gains C_i^T B_i."""
        return np.einsum("kij,kij->ki", self.weights, self.basis(surface))

    def update(self, surface: np.ndarray, dt: np.ndarray) -> None:
        """One explicit-Euler step of dC_i/dt = varsigma B_i |U_i| - leakage C_i over each row's dt (n,),
        then the projection."""
        u = np.abs(np.asarray(surface, float))[:, :, None]
        step = np.asarray(dt, float)[:, None, None]
        self.weights += step * (self.rate * self.basis(surface) * u - self.leakage * self.weights)
        np.clip(self.weights, 0.0, self.weight_bound, out=self.weights)

    @property
    def weight_norm(self) -> np.ndarray:
        """(n,) Frobenius norms of each row's weights."""
        flat = np.ascontiguousarray(self.weights.reshape(len(self.weights), -1))
        # a stacked 1 x m @ m x 1 product: the sum of one robot's np.linalg.norm (a plain sum is not)
        return np.sqrt((flat[:, None, :] @ flat[:, :, None])[:, 0, 0])
