"""Replay memory D of Algorithm 1 (Table 2: capacity 1e7), grown as it fills, then a ring buffer.

Each transition is one row of a float32 matrix ``[s | s' | r | a | terminated | demonstration]``
(2 obs_dim + 4 floats; the action index is stored as a float, exact below 2^24), so that sampling a row
is one random memory access. ``demonstration`` marks the transitions whose action Q_single chose (policy
reuse, Algorithm 2 lines 12-14): the remedies of the two-robot runs treat them as demonstrations. With
``robot_values_dim`` > 0 each row also keeps Q_single(s_k, .) of every robot for s and for s'
(``[... | q(s) | q(s')]``, ``learn.networks.PairPrior.robot_values``): a residual Q_multi and
kickstarting combine them in every update instead of running Q_single on 2 x 512 states.

The matrix starts at one chunk (65536 rows) and grows by whole chunks, at least by a quarter of its size
each time (``ndarray.resize``: glibc moves large blocks with mremap, so growing seldom copies), up to
``capacity``: RAM follows what is stored, not the capacity. Once full, new rows overwrite the oldest.

Checkpoints are incremental (:meth:`ReplayMemory.save`): each chunk is one ``.npy`` file, and a save
writes only the chunks changed since the previous one (a two-robot replay grows to 1.2 GB, of which
200 episodes change a few chunks of 20 MB).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

CHUNK = 65536  # rows per allocation step
MAX_ACTION = 2**24  # action indices must be below this (exact as float32)


class ReplayMemory:
    """Transitions (s, a, r, s', terminated, demonstration) for uniform minibatch sampling (DQN
    experience replay)."""

    def __init__(
        self, capacity: int, obs_dim: int, device: str | torch.device = "cpu", robot_values_dim: int = 0
    ) -> None:
        if capacity < 1:
            raise ValueError(f"capacity must be >= 1, got {capacity}")
        if obs_dim < 1:
            raise ValueError(f"obs_dim must be >= 1, got {obs_dim}")
        if robot_values_dim < 0:
            raise ValueError(f"robot_values_dim must be >= 0, got {robot_values_dim}")
        self.capacity, self.obs_dim, self.device = int(capacity), int(obs_dim), torch.device(device)
        self.robot_values_dim = v = int(robot_values_dim)
        d = self.obs_dim
        self._cols = {"obs": slice(0, d), "next_obs": slice(d, 2 * d), "rewards": 2 * d, "actions": 2 * d + 1}
        self._cols["terminated"] = 2 * d + 2
        self._cols["demonstration"] = 2 * d + 3
        if v:
            self._cols["robot_values"] = slice(2 * d + 4, 2 * d + 4 + v)
            self._cols["next_robot_values"] = slice(2 * d + 4 + v, 2 * d + 4 + 2 * v)
        self._rows = np.zeros((0, 2 * d + 4 + 2 * v), np.float32)
        self._size = 0  # rows stored
        self._pos = 0  # next row to write (the oldest row once full)
        self._saved: list[str] = []  # the chunk files of the last save (or load), by chunk index
        self._dirty: set[int] = set()  # chunks written since then
        self._saves = 0  # saves so far (makes every chunk file name new)

    def _reserve(self, rows: int) -> None:
        """Make room for ``rows`` rows (at most the capacity), growing by whole chunks."""
        have = len(self._rows)
        if rows > have:
            want = min(self.capacity, -(-max(rows, have + have // 4) // CHUNK) * CHUNK)
            # The matrix is never shared (sample and contents copy), so an in-place resize is safe.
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
        demonstration: np.ndarray | None = None,
        robot_values: np.ndarray | None = None,
        next_robot_values: np.ndarray | None = None,
    ) -> None:
        """Store N transitions: obs, next_obs (N, obs_dim); actions (ints), rewards, terminated,
        demonstration (N,) (``None``: none is a demonstration); robot_values, next_robot_values
        (N, robot_values_dim) exactly when the memory keeps them."""
        batch = {"obs": obs, "actions": actions, "rewards": rewards, "next_obs": next_obs}
        batch = {k: np.asarray(v) for k, v in batch.items()} | {"terminated": np.asarray(terminated, bool)}
        if demonstration is None:
            demonstration = np.zeros(len(batch["terminated"]), bool)
        batch["demonstration"] = np.asarray(demonstration, bool)
        if (robot_values is None or next_robot_values is None) != (self.robot_values_dim == 0):
            raise ValueError(
                f"robot_values and next_robot_values are needed exactly when robot_values_dim > 0 (it is "
                f"{self.robot_values_dim})"
            )
        if self.robot_values_dim:
            batch["robot_values"], batch["next_robot_values"] = map(
                np.asarray, (robot_values, next_robot_values)
            )
        widths = {"obs": self.obs_dim, "next_obs": self.obs_dim}
        widths |= dict.fromkeys(("robot_values", "next_robot_values"), self.robot_values_dim)
        obs_shape = batch["obs"].shape
        n = obs_shape[0] if len(obs_shape) == 2 else -1
        for name, arr in batch.items():
            shape = (n, widths[name]) if name in widths else (n,)
            if arr.shape != shape or n < 0:
                want = f"(N, {widths[name]})" if len(shape) == 2 else "(N,)"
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
            if rows.stop > rows.start:
                self._dirty.update(range(rows.start // CHUNK, (rows.stop - 1) // CHUNK + 1))
        self._pos = (self._pos + n) % self.capacity
        self._size = min(self.capacity, self._size + n)

    def sample(self, batch_size: int, rng: np.random.Generator) -> tuple[torch.Tensor, ...]:
        """``batch_size`` rows uniformly with replacement (the only randomness: ``rng``), as tensors on
        the device: obs float32 (B, obs_dim), actions int64 (B,), rewards float32 (B,), next_obs
        float32 (B, obs_dim), terminated bool (B,), demonstration bool (B,) (and robot_values,
        next_robot_values float32 (B, robot_values_dim) when the memory keeps them)."""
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
        """(obs, actions, rewards, next_obs, terminated, demonstration[, robot_values,
        next_robot_values]) of packed rows, as new contiguous arrays."""
        c = self._cols
        values = (
            (rows[:, c["robot_values"]].copy(), rows[:, c["next_robot_values"]].copy())
            if self.robot_values_dim
            else ()
        )
        return (
            rows[:, c["obs"]].copy(),
            rows[:, c["actions"]].astype(np.int64),
            rows[:, c["rewards"]].copy(),
            rows[:, c["next_obs"]].copy(),
            rows[:, c["terminated"]] != 0,
            rows[:, c["demonstration"]] != 0,
            *values,
        )

    def contents(self) -> tuple[np.ndarray, ...]:
        """Every stored transition, in storage order: (obs, actions, rewards, next_obs, terminated,
        demonstration[, robot_values, next_robot_values])."""
        return self._split(self._rows[: self._size])

    def save(self, directory: Path, name: str) -> dict:
        """Write the chunks changed since the last save to ``directory`` as ``{name}.{chunk}.{save}.npy``
        and return the manifest for :meth:`load`. No file the previous manifest lists is overwritten, so
        it stays valid until the caller has stored the new one; :func:`remove_unlisted` then drops the
        files that only the old one listed."""
        self._saves += 1
        chunks = -(-self._size // CHUNK)
        files = self._saved[:chunks] + [""] * (chunks - len(self._saved))
        for i in range(chunks):
            if i in self._dirty or not files[i]:
                files[i] = f"{name}.{i}.{self._saves}.npy"
                np.save(directory / files[i], self._rows[i * CHUNK : min((i + 1) * CHUNK, self._size)])
        self._saved, self._dirty = files, set()
        return {
            "capacity": self.capacity, "obs_dim": self.obs_dim, "robot_values_dim": self.robot_values_dim,
            "size": self._size, "pos": self._pos, "saves": self._saves, "chunks": files,
        }  # fmt: skip

    def load(self, directory: Path, manifest: dict) -> None:
        """Restore what :meth:`save` wrote (same capacity, obs_dim and robot_values_dim; a manifest without
        the last is from before it existed: 0); a missing or damaged chunk file is a ``ValueError`` naming
        it."""
        saved = (manifest["capacity"], manifest["obs_dim"], manifest.get("robot_values_dim", 0))
        if saved != (self.capacity, self.obs_dim, self.robot_values_dim):
            raise ValueError(
                f"the saved replay memory has capacity, obs_dim, robot_values_dim {saved}; this memory has "
                f"{(self.capacity, self.obs_dim, self.robot_values_dim)}"
            )
        size, pos, files = int(manifest["size"]), int(manifest["pos"]), list(manifest["chunks"])
        if not (
            0 <= size <= self.capacity
            and 0 <= pos < self.capacity
            and (size == self.capacity or pos == size)
            and len(files) == -(-size // CHUNK)
        ):
            raise ValueError(f"the saved replay memory has an inconsistent size {size} / pos {pos}")
        self._rows = np.zeros((0, self._rows.shape[1]), np.float32)
        self._reserve(size)
        for i, file in enumerate(files):
            want = (min(CHUNK, size - i * CHUNK), self._rows.shape[1])
            try:
                rows = np.load(directory / file)
            except (OSError, ValueError) as exc:
                raise ValueError(f"replay chunk {directory / file} is missing or damaged: {exc}") from None
            if rows.shape != want or rows.dtype != np.float32:
                raise ValueError(f"replay chunk {directory / file} holds {rows.shape}, expected {want}")
            self._rows[i * CHUNK : i * CHUNK + want[0]] = rows
        self._size, self._pos = size, pos
        self._saved, self._dirty, self._saves = files, set(), int(manifest["saves"])


def remove_unlisted(directory: Path, manifests: list[dict]) -> None:
    """Delete the chunk files in ``directory`` that none of ``manifests`` lists (superseded by a save,
    or left by a save that died before its manifest was stored)."""
    keep = {file for manifest in manifests for file in manifest["chunks"]}
    for path in directory.glob("*.npy"):
        if path.name not in keep:
            path.unlink()
