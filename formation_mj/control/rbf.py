"""RBF-network switching gain of seed 000 eqs. 21-24 (docs/models.md §1.6; after Asif, Khan & Cai 2014).

One network per sliding channel i with the channel's sliding variable U_i as its only input:
b_ij = exp(-(U_i - a_ij)^2 / (2 lambda^2)) (the seed lost the minus sign and the square),
sigma_i = C_i^T B_i, and the adaptive law dC_i/dt = varsigma B_i |U_i|, which can only grow.
Two additions, both off by default or documented in docs/seed000.md §2.3: a projection
0 <= c_ij <= c_max that bounds the weights, and an optional leakage -varsigma_l C_i.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


class RBFSwitchingGain:
    """Per-channel Gaussian RBF networks whose output is the switching gain sigma.

    Args:
        n_channels: number of sliding variables.
        centres: (n_nodes,) node centres a_ij, shared by the channels.
        width: expansion constant lambda > 0.
        rate: adaptation rate varsigma > 0.
        initial_weight: C_i(0), every weight.
        weight_bound: c_max, the projection bound of every weight (np.inf for none).
        leakage: varsigma_l >= 0 of the optional leakage term.
    """

    def __init__(
        self,
        n_channels: int,
        centres: Sequence[float],
        width: float,
        rate: float,
        initial_weight: float,
        weight_bound: float = np.inf,
        leakage: float = 0.0,
    ):
        if width <= 0.0 or rate <= 0.0 or leakage < 0.0:
            raise ValueError(f"need width > 0, rate > 0, leakage >= 0; got {width}, {rate}, {leakage}")
        self.centres = np.asarray(centres, float)
        self.width = float(width)
        self.rate = float(rate)
        self.weight_bound = float(weight_bound)
        self.leakage = float(leakage)
        self.weights = np.full((n_channels, len(self.centres)), float(initial_weight))

    def basis(self, surface: np.ndarray) -> np.ndarray:
        """B: (n_channels, n_nodes) Gaussian activations of the sliding variables (n_channels,)."""
        u = np.asarray(surface, float)[:, None]
        return np.exp(-((u - self.centres) ** 2) / (2.0 * self.width**2))

    def gain(self, surface: np.ndarray) -> np.ndarray:
        """sigma: (n_channels,) switching gains C_i^T B_i."""
        return np.einsum("ij,ij->i", self.weights, self.basis(surface))

    def update(self, surface: np.ndarray, dt: float) -> None:
        """One explicit-Euler step of dC_i/dt = varsigma B_i |U_i| - leakage C_i, then the projection."""
        u = np.abs(np.asarray(surface, float))[:, None]
        self.weights += dt * (self.rate * self.basis(surface) * u - self.leakage * self.weights)
        np.clip(self.weights, 0.0, self.weight_bound, out=self.weights)

    @property
    def weight_norm(self) -> float:
        """Frobenius norm of all weights."""
        return float(np.linalg.norm(self.weights))
