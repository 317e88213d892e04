"""Replay memory D of Algorithm 1 (Table 2: capacity 1e7), grown as it fills, then a ring buffer.

Each transition is one row of a float32 matrix ``[s | s' | r | a | terminated]`` (2 obs_dim + 3
floats; the action index is stored as a float, exact below 2^24), so that sampling a row is one random
memory access. The matrix starts at one chunk (65536 rows) and grows by whole chunks, at least by a
quarter of its size each time (``ndarray.resize``: glibc moves large blocks with mremap, so growing
seldom copies), up to ``capacity``: RAM follows what is stored, not the capacity. Once full, new rows
overwrite the oldest.
"""

from __future__ import annotations

import numpy as np
import torch

CHUNK = 65536  # rows per allocation step
MAX_ACTION = 2**24  # action indices must be below this (exact as float32)


class ReplayMemory:
    """Transitions (s, a, r, s', terminated) for uniform minibatch sampling (DQN experience replay)."""

    def __init__(self, capacity: int, obs_dim: int, device: str | torch.device = "cpu") -> None:
        if capacity < 1:
            raise ValueError(f"capacity must be >= 1, got {capacity}")
        if obs_dim < 1:
            raise ValueError(f"obs_dim must be >= 1, got {obs_dim}")
        self.capacity, self.obs_dim, self.device = int(capacity), int(obs_dim), torch.device(device)
        d = self.obs_dim
        self._cols = {"obs": slice(0, d), "next_obs": slice(d, 2 * d), "rewards": 2 * d, "actions": 2 * d + 1}
        self._cols["terminated"] = 2 * d + 2
        self._rows = np.zeros((0, 2 * d + 3), np.float32)
        self._size = 0  # rows stored
        self._pos = 0  # next row to write (the oldest row once full)

    def _reserve(self, rows: int) -> None:
        """Make room for ``rows`` rows (at most the capacity), growing by whole chunks."""
        have = len(self._rows)
        if rows > have:
            want = min(self.capacity, -(-max(rows, have + have // 4) // CHUNK) * CHUNK)
            # The matrix is never shared (sample and state_dict copy), so an in-place resize is safe.
            self._rows.resize((want, self._rows.shape[1]), refcheck=False)

    def __len__(self) -> int:
        return self._size

    @property
    def nbytes(self) -> int:
        """Bytes allocated for the rows (grows with what is stored, not with the capacity)."""
        return self._rows.nbytes

    def add(
        self,
        obs: np.ndarray,
        actions: np.ndarray,
        rewards: np.ndarray,
        next_obs: np.ndarray,
        terminated: np.ndarray,
    ) -> None:
        """Store N transitions: obs, next_obs (N, obs_dim); actions (ints), rewards, terminated (N,)."""
        batch = {"obs": obs, "actions": actions, "rewards": rewards, "next_obs": next_obs}
        batch = {k: np.asarray(v) for k, v in batch.items()} | {"terminated": np.asarray(terminated, bool)}
        obs_shape = batch["obs"].shape
        n = obs_shape[0] if len(obs_shape) == 2 else -1
        for name, arr in batch.items():
            shape = (n, self.obs_dim) if name in ("obs", "next_obs") else (n,)
            if arr.shape != shape or n < 0:
                want = f"(N, {self.obs_dim})" if len(shape) == 2 else "(N,)"
                raise ValueError(f"{name} must have shape {want} with the same N for all, got {arr.shape}")
        a = batch["actions"]
        if n and (not np.issubdtype(a.dtype, np.integer) or a.min() < 0 or a.max() >= MAX_ACTION):
            raise ValueError(f"actions must be integers in [0, {MAX_ACTION}), got dtype {a.dtype}")
        if n > self.capacity:  # only the newest capacity rows would survive
            batch = {k: v[n - self.capacity :] for k, v in batch.items()}
            n = self.capacity
        if n == 0:
            return
        self._reserve(self._size + n)
        first = min(n, self.capacity - self._pos)  # rows before the ring wraps
        for part, rows in (
            (slice(0, first), slice(self._pos, self._pos + first)),
            (slice(first, n), slice(0, n - first)),
        ):
            for name, col in self._cols.items():
                self._rows[rows, col] = batch[name][part]
        self._pos = (self._pos + n) % self.capacity
        self._size = min(self.capacity, self._size + n)

    def sample(
        self, batch_size: int, rng: np.random.Generator
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """``batch_size`` rows uniformly with replacement (the only randomness: ``rng``), as tensors on
        the device: obs float32 (B, obs_dim), actions int64 (B,), rewards float32 (B,), next_obs
        float32 (B, obs_dim), terminated bool (B,)."""
        if batch_size < 1:
            raise ValueError(f"batch_size must be >= 1, got {batch_size}")
        if self._size == 0:
            raise ValueError("cannot sample from an empty replay memory")
        rows = self._rows.take(rng.integers(0, self._size, batch_size), axis=0)
        out = tuple(torch.from_numpy(x) for x in self._split(rows))
        if self.device.type != "cpu":
            out = tuple(t.to(self.device, non_blocking=True) for t in out)
        return out  # type: ignore[return-value]

    def _split(self, rows: np.ndarray) -> tuple[np.ndarray, ...]:
        """(obs, actions, rewards, next_obs, terminated) of packed rows, as new contiguous arrays."""
        c = self._cols
        return (
            rows[:, c["obs"]].copy(),
            rows[:, c["actions"]].astype(np.int64),
            rows[:, c["rewards"]].copy(),
            rows[:, c["next_obs"]].copy(),
            rows[:, c["terminated"]] != 0,
        )

    def state_dict(self) -> dict:
        """The stored rows only (compact numpy copies per field, in storage order) and the ring position."""
        fields = dict(
            zip(
                ("obs", "actions", "rewards", "next_obs", "terminated"),
                self._split(self._rows[: self._size]),
                strict=True,
            )
        )
        return {
            "capacity": self.capacity,
            "obs_dim": self.obs_dim,
            "size": self._size,
            "pos": self._pos,
            **fields,
        }

    def load_state_dict(self, sd: dict) -> None:
        """Restore what :meth:`state_dict` returned (same capacity and obs_dim)."""
        if sd["capacity"] != self.capacity or sd["obs_dim"] != self.obs_dim:
            raise ValueError(
                f"state_dict has capacity {sd['capacity']}, obs_dim {sd['obs_dim']}; this memory has "
                f"capacity {self.capacity}, obs_dim {self.obs_dim}"
            )
        size, pos = int(sd["size"]), int(sd["pos"])
        if not (
            0 <= size <= self.capacity and 0 <= pos < self.capacity and (size == self.capacity or pos == size)
        ):
            raise ValueError(f"state_dict has an inconsistent size {size} / pos {pos}")
        self._rows = np.zeros((0, self._rows.shape[1]), np.float32)
        self._size = self._pos = 0
        self.add(sd["obs"], sd["actions"], sd["rewards"], sd["next_obs"], sd["terminated"])
        self._pos = pos
