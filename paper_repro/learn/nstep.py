"""n-step returns for the replay memory (beyond the paper; Sutton and Barto 2018, Sec. 7.1; one of the
parts of Rainbow, Hessel et al. 2018).

Each env keeps the last n transitions of its episode; the replay receives
``(s_t, a_t, r_t + gamma r_{t+1} + ... + gamma^(n-1) r_{t+n-1}, s_{t+n}, terminated, demonstration_t)``
(the last: whether Q_single chose a_t), and the update
bootstraps with ``gamma^n`` (``UpdateSettings.n_step``). At the end of an episode a success hands over the
window's remaining transitions with their shorter returns (terminal: nothing to bootstrap); a truncation
at T drops them, since their bootstrap would need ``gamma^m`` with m < n (n - 1 of T transitions lost).
With n = 1 every transition passes through unchanged.
"""

from __future__ import annotations

import collections

import numpy as np


class NStepReturns:
    """The per-env windows of the last n transitions and the n-step transitions they turn into."""

    def __init__(self, num_envs: int, n: int, gamma: float) -> None:
        if n < 1:
            raise ValueError(f"n_step must be >= 1, got {n}")
        self.n, self.gamma = int(n), float(gamma)
        self._windows: list[collections.deque] = [collections.deque() for _ in range(num_envs)]

    def _emit(self, window: collections.deque, next_obs: np.ndarray, terminated: bool) -> tuple:
        """The oldest transition of ``window`` with its (possibly shorter) discounted return."""
        ret = sum(self.gamma**k * r for k, (_, _, r, _) in enumerate(window))
        obs, action, _, demonstration = window.popleft()
        return obs, action, ret, next_obs, terminated, demonstration

    def push(
        self,
        obs: np.ndarray,
        actions: np.ndarray,
        rewards: np.ndarray,
        next_obs: np.ndarray,
        terminated: np.ndarray,
        truncated: np.ndarray,
        active: np.ndarray,
        demonstration: np.ndarray,
    ) -> tuple[np.ndarray, ...]:
        """One control step of every env (the arguments are per env, ``(E, ...)``; ``active``: the envs
        that took it); returns the n-step transitions ready for ``ReplayMemory.add``."""
        out = []
        for env in np.flatnonzero(active):
            window = self._windows[env]
            window.append((obs[env].copy(), actions[env], float(rewards[env]), bool(demonstration[env])))
            if len(window) == self.n:
                out.append(self._emit(window, next_obs[env].copy(), bool(terminated[env])))
            if terminated[env]:
                while window:
                    out.append(self._emit(window, next_obs[env].copy(), True))
            elif truncated[env]:
                window.clear()
        if not out:
            width = obs.shape[1:]
            empty = np.zeros((0, *width), dtype=obs.dtype)
            flags = np.zeros(0, dtype=bool)
            return empty, np.zeros(0, dtype=actions.dtype), np.zeros(0), empty.copy(), flags, flags.copy()
        o, a, r, o1, d, demo = zip(*out, strict=True)
        a = np.array(a, dtype=actions.dtype)
        return np.stack(o), a, np.array(r), np.stack(o1), np.array(d), np.array(demo)

    def state_dict(self) -> dict:
        return {"windows": [list(window) for window in self._windows]}

    def load_state_dict(self, state: dict) -> None:
        self._windows = [collections.deque(window) for window in state["windows"]]
