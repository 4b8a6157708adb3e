"""What the laws see of the robots at one control step: all states as arrays, with the per-robot
`RobotState`s and name-keyed views built only when a law asks for them."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from formation_mj.control.base import ReferenceSample, RobotState


class Others(Mapping):
    """A read-only view of a mapping without one key."""

    __slots__ = ("_data", "_skip")

    def __init__(self, data: Mapping, skip: str):
        self._data, self._skip = data, skip

    def __getitem__(self, key: str):
        if key == self._skip:
            raise KeyError(key)
        return self._data[key]

    def __iter__(self):
        return (k for k in self._data if k != self._skip)

    def __len__(self) -> int:
        return len(self._data) - (self._skip in self._data)


def leader_state_from_reference(ref: ReferenceSample, t: float) -> RobotState:
    """A virtual leader's exact state."""
    return RobotState(x=float(ref.p[0]), y=float(ref.p[1]), theta=ref.theta, u=ref.v, omega=ref.omega,
                      a=ref.dv, alpha=ref.domega, stamp=t)


class StateList(Sequence):
    """The robots' measured states at one control step: (R, 8) rows (`STATE_COLUMNS`), (R, W_max)
    wheel rates and (R,) steering angles, with each `RobotState` built only when a law asks for it."""

    def __init__(self, rows: np.ndarray, rates: np.ndarray, steer: np.ndarray, stamp: float, wheels: Sequence[int]):
        self.rows, self.rates, self.steer, self.stamp, self._wheels = rows, rates, steer, stamp, wheels
        self._built: list[RobotState | None] = [None] * len(rows)

    def __len__(self) -> int:
        return len(self.rows)

    def __getitem__(self, i: int) -> RobotState:  # type: ignore[override]
        s = self._built[i]
        if s is None:
            s = self._built[i] = RobotState(*self.rows[i].tolist(),  # type: ignore[misc]  # the 8 STATE_COLUMNS
                                            wheel_rates=self.rates[i, : self._wheels[i]].copy(),
                                            steer=float(self.steer[i]), stamp=self.stamp)
        return s


class StateMap(Mapping):
    """A `StateList` by robot name."""

    __slots__ = ("_index", "_states")

    def __init__(self, index: Mapping[str, int], states: StateList):
        self._index, self._states = index, states

    def __getitem__(self, name: str) -> RobotState:
        return self._states[self._index[name]]

    def __iter__(self):
        return iter(self._index)

    def __len__(self) -> int:
        return len(self._index)


def state_row(s: RobotState) -> list[float]:
    return [s.x, s.y, s.theta, s.u, s.w, s.omega, s.a, s.alpha]
