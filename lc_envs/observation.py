"""The observation of a plant: named slices of [qpos; qvel; H_d], with measurement noise."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["ObservationLayout", "as_slice"]


def as_slice(index: np.ndarray) -> slice | np.ndarray:
    """A contiguous ascending index as a slice (views, no copies), any other as it is."""
    if len(index) and np.array_equal(index, np.arange(index[0], index[0] + len(index))):
        return slice(int(index[0]), int(index[0]) + len(index))
    return index


class ObservationLayout:
    """Where each named part of the observation comes from in MuJoCo's state.

    Args:
        slices: the observation's parts, name -> slice (``"H_d"`` among them).
        state_address: name -> (indices in qpos or qvel, is-velocity) for every other part.
        nq, nv: sizes of MuJoCo's qpos and qvel.
    """

    def __init__(self, slices: dict[str, slice], state_address: Callable[[str], tuple[np.ndarray, bool]],
                 nq: int, nv: int):
        self.size = max(s.stop for s in slices.values())
        #: indices into [qpos; qvel; H_d] that give the observation
        self.index = np.zeros(self.size, dtype=int)
        for key, sl in slices.items():
            if key == "H_d":
                self.index[sl] = nq + nv
            else:
                adr, is_vel = state_address(key)
                self.index[sl] = adr + (nq if is_vel else 0)
        self._identity = bool(np.array_equal(self.index, np.arange(self.size)))
        h_d = np.arange(self.size)[slices["H_d"]]
        self._state_index = np.delete(self.index, h_d)
        #: the entries measurement noise applies to (all but H_d)
        self.noise_mask = ~np.isin(np.arange(self.size), h_d)
        self._n_noisy = int(self.noise_mask.sum())

    def observe(self, qpos: np.ndarray, qvel: np.ndarray, h_d: float, noise: float = 0.0,
                rng: np.random.Generator | None = None) -> np.ndarray:
        """The observation (a new array), with Gaussian noise of std ``noise`` from ``rng`` on the state."""
        obs = np.concatenate((qpos, qvel, (h_d,)))
        if not self._identity:
            obs = obs.take(self.index)
        if noise > 0.0:
            obs[self.noise_mask] += noise * rng.standard_normal(self._n_noisy)
        return obs

    def state(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """The exact state in the observation's layout without H_d."""
        return np.concatenate((qpos, qvel)).take(self._state_index)
