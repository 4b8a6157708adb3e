"""l-psi feedback linearization of Desai/Das (seed 004 eq. 23-27; docs/models.md §1.2).

Implemented in the form without division by cos(gamma): v_j = a cos g - b sin g,
w_j = (a sin g + b cos g)/d, which gives l_dot = alpha1 (l_d - l), psi_dot = alpha2 (psi_d - psi).
One implementation on arrays serves every follower of a scene at once (`step_rows`);
one robot alone runs it as a block of one (`Controller.step`).
"""

from __future__ import annotations

import numpy as np

from formation_mj.control.base import BatchObservation, Controller
from formation_mj.control.controllers import register_controller
from formation_mj.control.gains import rate
from formation_mj.control.geometry import l_psi_many, wrap


@register_controller()
class LPsiFL(Controller):
    name = "l_psi_fl"
    role = "follower"
    source = "seed 004 eq. 23-27 (Desai, Ostrowski & Kumar 2001; Das et al. 2002 SBC)"
    description = "separation-bearing feedback linearization; l and psi errors decay at rates alpha1, alpha2"
    defaults = {"alpha1": 2.0, "alpha2": 2.0}
    gain_ranges = {
        "alpha1": rate("the closed loop l_dot = alpha1 (l_d - l) converges only for alpha1 > 0"),
        "alpha2": rate("the closed loop psi_dot = alpha2 (psi_d - psi) converges only for alpha2 > 0"),
    }
    signals = ("l", "psi")
    signal_units = {"l": "m", "psi": "rad"}

    def setup(self) -> None:
        laws = self.members
        self.d = np.array([law.params.lookahead for law in laws])
        self.alpha1 = np.array([law.gains["alpha1"] for law in laws], float)
        self.alpha2 = np.array([law.gains["alpha2"] for law in laws], float)
        self.l = self.psi = np.full(len(laws), np.nan)

    def step_rows(self, obs: BatchObservation) -> np.ndarray:
        lead, slot = obs.leader, obs.slots
        assert lead is not None and slot is not None  # a follower group always gets its leaders' rows and slots
        l, psi, g = l_psi_many(lead[:, :3], obs.own[:, :3], self.d)
        self.l, self.psi = l, psi
        v_i, w_i = lead[:, 3], lead[:, 5]
        a = self.alpha1 * (slot[:, 0] - l) + v_i * np.cos(psi) + slot[:, 2]
        b = l * (self.alpha2 * wrap(slot[:, 1] - psi) + slot[:, 3] + w_i) - v_i * np.sin(psi)
        cg, sg = np.cos(g), np.sin(g)
        return np.column_stack([a * cg - b * sg, (a * sg + b * cg) / self.d])

    def diagnostics_rows(self) -> dict[str, np.ndarray]:
        return {"l": self.l, "psi": self.psi}
