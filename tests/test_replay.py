"""Replay memory: grows with what it stores, ring overwrite, reproducible sampling, checkpoints."""

import numpy as np
import pytest
import torch

from paper_repro.learn.replay import CHUNK, ReplayMemory, remove_unlisted

DIM = 36


def transitions(start: int, n: int, dim: int = DIM):
    """n transitions whose every field encodes its index (start, start + 1, ...)."""
    idx = np.arange(start, start + n)
    obs = np.repeat(idx[:, None], dim, axis=1).astype(np.float32)
    return obs, idx % 7, idx.astype(np.float32) / 2, obs + 0.5, idx % 3 == 0, idx % 5 == 0


def test_memory_grows_with_what_is_stored() -> None:
    capacity = 10**7  # Table 2
    memory = ReplayMemory(capacity, DIM)
    full_size = capacity * (2 * DIM + 4) * 4
    assert memory.nbytes == 0 and len(memory) == 0
    memory.add(*transitions(0, 10))
    small = memory.nbytes
    assert len(memory) == 10
    assert 0 < small <= CHUNK * (2 * DIM + 4) * 4 < full_size / 100
    memory.add(*transitions(10, CHUNK))
    assert memory.nbytes > small
    assert memory.nbytes < full_size / 50
    assert len(memory) == CHUNK + 10


def test_ring_overwrites_the_oldest() -> None:
    memory = ReplayMemory(5, 2)
    memory.add(*transitions(0, 3, dim=2))
    memory.add(*transitions(3, 4, dim=2))
    assert len(memory) == 5
    obs, actions = memory.contents()[:2]
    np.testing.assert_array_equal(obs[:, 0], [5, 6, 2, 3, 4])  # storage order
    np.testing.assert_array_equal(actions, np.array([5, 6, 2, 3, 4]) % 7)
    memory.add(*transitions(7, 1, dim=2))  # the oldest row (2) is the next one overwritten
    np.testing.assert_array_equal(memory.contents()[0][:, 0], [5, 6, 7, 3, 4])
    memory.add(*transitions(100, 12, dim=2))  # more than the capacity at once: the newest 5 stay
    assert sorted(memory.contents()[0][:, 0]) == [107, 108, 109, 110, 111]


def test_sampling_is_reproducible_and_consistent() -> None:
    memory = ReplayMemory(1000, DIM)
    memory.add(*transitions(0, 300))
    a = memory.sample(64, np.random.default_rng(0))
    b = memory.sample(64, np.random.default_rng(0))
    for x, y in zip(a, b, strict=True):
        assert torch.equal(x, y)
    obs, actions, rewards, next_obs, terminated, demonstration = a
    assert obs.shape == next_obs.shape == (64, DIM)
    assert actions.shape == rewards.shape == terminated.shape == demonstration.shape == (64,)
    assert (obs.dtype, actions.dtype, rewards.dtype, terminated.dtype, demonstration.dtype) == (
        torch.float32,
        torch.int64,
        torch.float32,
        torch.bool,
        torch.bool,
    )
    idx = obs[:, 0].long()  # every field of a sampled row belongs to the same transition
    assert torch.equal(obs, obs[:, :1].expand(-1, DIM))
    assert torch.equal(actions, idx % 7)
    assert torch.equal(rewards, idx.float() / 2)
    assert torch.equal(next_obs, obs + 0.5)
    assert torch.equal(terminated, idx % 3 == 0)
    assert torch.equal(demonstration, idx % 5 == 0)
    assert len(set(idx.tolist())) > 40  # uniform with replacement over 300 rows
    c = memory.sample(64, np.random.default_rng(1))
    assert not torch.equal(c[0], a[0])


def _same_samples(a: ReplayMemory, b: ReplayMemory) -> None:
    rng_a, rng_b = np.random.default_rng(5), np.random.default_rng(5)
    for x, y in zip(a.sample(32, rng_a), b.sample(32, rng_b), strict=True):
        assert torch.equal(x, y)


def test_save_load_round_trip(tmp_path) -> None:
    memory = ReplayMemory(100, DIM)
    memory.add(*transitions(0, 130))  # wrapped
    manifest = memory.save(tmp_path, "replay0")
    restored = ReplayMemory(100, DIM)
    restored.load(tmp_path, manifest)
    assert len(restored) == 100
    _same_samples(memory, restored)
    memory.add(*transitions(500, 3))
    restored.add(*transitions(500, 3))  # the ring continues at the same position
    for x, y in zip(memory.contents(), restored.contents(), strict=True):
        np.testing.assert_array_equal(x, y)

    partial = ReplayMemory(100, DIM)
    partial.add(*transitions(0, 7))
    again = ReplayMemory(100, DIM)
    again.load(tmp_path, partial.save(tmp_path, "partial"))
    assert len(again) == 7 and again.nbytes <= partial.nbytes
    with pytest.raises(ValueError, match="capacity"):
        ReplayMemory(50, DIM).load(tmp_path, manifest)


def test_save_writes_only_the_changed_chunks(tmp_path) -> None:
    dim = 2
    memory = ReplayMemory(3 * CHUNK, dim)
    memory.add(*transitions(0, 2 * CHUNK + 10, dim=dim))
    first = memory.save(tmp_path, "replay0")
    assert len(first["chunks"]) == 3
    memory.add(*transitions(2 * CHUNK + 10, 5, dim=dim))  # only the last chunk changes
    second = memory.save(tmp_path, "replay0")
    assert second["chunks"][:2] == first["chunks"][:2] and second["chunks"][2] != first["chunks"][2]
    assert len(list(tmp_path.glob("*.npy"))) == 4  # the superseded file stays until it is unlisted
    remove_unlisted(tmp_path, [second])
    assert sorted(p.name for p in tmp_path.glob("*.npy")) == sorted(second["chunks"])
    memory.add(*transitions(10**6, CHUNK, dim=dim))  # fills the last chunk and wraps into the first
    third = memory.save(tmp_path, "replay0")
    assert third["chunks"][1] == second["chunks"][1]
    assert third["chunks"][0] != second["chunks"][0] and third["chunks"][2] != second["chunks"][2]
    restored = ReplayMemory(3 * CHUNK, dim)
    restored.load(tmp_path, third)
    for x, y in zip(memory.contents(), restored.contents(), strict=True):
        np.testing.assert_array_equal(x, y)
    (tmp_path / third["chunks"][1]).unlink()
    with pytest.raises(ValueError, match=f"replay chunk .*{third['chunks'][1]}"):
        ReplayMemory(3 * CHUNK, dim).load(tmp_path, third)


def test_shape_errors() -> None:
    memory = ReplayMemory(10, DIM)
    obs, actions, rewards, next_obs, terminated, demonstration = transitions(0, 4)
    with pytest.raises(ValueError, match="demonstration"):
        memory.add(obs, actions, rewards, next_obs, terminated, demonstration[:3])
    with pytest.raises(ValueError, match="obs"):
        memory.add(obs[:, :3], actions, rewards, next_obs, terminated)
    with pytest.raises(ValueError, match="next_obs"):
        memory.add(obs, actions, rewards, next_obs[:2], terminated)
    with pytest.raises(ValueError, match="rewards"):
        memory.add(obs, actions, rewards[:, None], next_obs, terminated)
    with pytest.raises(ValueError, match="terminated"):
        memory.add(obs, actions, rewards, next_obs, terminated[:3])
    with pytest.raises(ValueError, match="actions"):
        memory.add(obs, -actions - 1, rewards, next_obs, terminated)
    with pytest.raises(ValueError, match="empty"):
        memory.sample(4, np.random.default_rng(0))
    memory.add(obs, actions, rewards, next_obs, terminated)
    with pytest.raises(ValueError, match="batch_size"):
        memory.sample(0, np.random.default_rng(0))


def test_robot_values_travel_with_their_rows(tmp_path) -> None:
    """With robot_values_dim > 0 every row keeps the robots' Q_single values of s and s' (a residual
    Q_multi, kickstarting): sampled with their row, through the ring and a checkpoint; required exactly
    then, and a checkpoint of another width is refused."""
    memory = ReplayMemory(50, DIM, robot_values_dim=12)
    for start in (0, 30):  # the second add wraps the ring
        obs, *rest = transitions(start, 30)
        values = np.repeat(obs[:, :1], 12, axis=1) * 10
        memory.add(obs, *rest, values, values + 1)
    obs, *_, values, next_values = memory.sample(64, np.random.default_rng(0))
    np.testing.assert_array_equal(values.numpy(), 10 * obs[:, :1].repeat(1, 12).numpy())
    np.testing.assert_array_equal(next_values.numpy(), values.numpy() + 1)
    manifest = memory.save(tmp_path, "replay0")
    restored = ReplayMemory(50, DIM, robot_values_dim=12)
    restored.load(tmp_path, manifest)
    for a, b in zip(restored.contents(), memory.contents(), strict=True):
        np.testing.assert_array_equal(a, b)
    with pytest.raises(ValueError, match="robot_values_dim"):
        ReplayMemory(50, DIM).load(tmp_path, manifest)
    with pytest.raises(ValueError, match="robot_values and next_robot_values are needed"):
        memory.add(*transitions(0, 2))
    with pytest.raises(ValueError, match="robot_values must have shape"):
        memory.add(*transitions(0, 2), np.zeros((2, 6)), np.zeros((2, 6)))
    with pytest.raises(ValueError, match="robot_values and next_robot_values are needed"):
        ReplayMemory(50, DIM).add(*transitions(0, 2), np.zeros((2, 12)), np.zeros((2, 12)))
