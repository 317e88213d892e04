"""Replay memory: grows with what it stores, ring overwrite, reproducible sampling, checkpoints."""

import numpy as np
import pytest
import torch

from paper_repro.learn.replay import CHUNK, ReplayMemory

DIM = 36


def transitions(start: int, n: int, dim: int = DIM):
    """n transitions whose every field encodes its index (start, start + 1, ...)."""
    idx = np.arange(start, start + n)
    obs = np.repeat(idx[:, None], dim, axis=1).astype(np.float32)
    return obs, idx % 7, idx.astype(np.float32) / 2, obs + 0.5, idx % 3 == 0


def test_memory_grows_with_what_is_stored() -> None:
    capacity = 10**7  # Table 2
    memory = ReplayMemory(capacity, DIM)
    full_size = capacity * (2 * DIM + 3) * 4
    assert memory.nbytes == 0 and len(memory) == 0
    memory.add(*transitions(0, 10))
    small = memory.nbytes
    assert len(memory) == 10
    assert 0 < small <= CHUNK * (2 * DIM + 3) * 4 < full_size / 100
    memory.add(*transitions(10, CHUNK))
    assert memory.nbytes > small
    assert memory.nbytes < full_size / 50
    assert len(memory) == CHUNK + 10


def test_ring_overwrites_the_oldest() -> None:
    memory = ReplayMemory(5, 2)
    memory.add(*transitions(0, 3, dim=2))
    memory.add(*transitions(3, 4, dim=2))
    assert len(memory) == 5
    sd = memory.state_dict()
    np.testing.assert_array_equal(sd["obs"][:, 0], [5, 6, 2, 3, 4])  # storage order
    np.testing.assert_array_equal(sd["actions"], np.array([5, 6, 2, 3, 4]) % 7)
    assert sd["pos"] == 2  # the oldest row (2) is the next one overwritten
    memory.add(*transitions(7, 1, dim=2))
    np.testing.assert_array_equal(memory.state_dict()["obs"][:, 0], [5, 6, 7, 3, 4])
    memory.add(*transitions(100, 12, dim=2))  # more than the capacity at once: the newest 5 stay
    assert sorted(memory.state_dict()["obs"][:, 0]) == [107, 108, 109, 110, 111]


def test_sampling_is_reproducible_and_consistent() -> None:
    memory = ReplayMemory(1000, DIM)
    memory.add(*transitions(0, 300))
    a = memory.sample(64, np.random.default_rng(0))
    b = memory.sample(64, np.random.default_rng(0))
    for x, y in zip(a, b, strict=True):
        assert torch.equal(x, y)
    obs, actions, rewards, next_obs, terminated = a
    assert obs.shape == next_obs.shape == (64, DIM)
    assert actions.shape == rewards.shape == terminated.shape == (64,)
    assert (obs.dtype, actions.dtype, rewards.dtype, terminated.dtype) == (
        torch.float32,
        torch.int64,
        torch.float32,
        torch.bool,
    )
    idx = obs[:, 0].long()  # every field of a sampled row belongs to the same transition
    assert torch.equal(obs, obs[:, :1].expand(-1, DIM))
    assert torch.equal(actions, idx % 7)
    assert torch.equal(rewards, idx.float() / 2)
    assert torch.equal(next_obs, obs + 0.5)
    assert torch.equal(terminated, idx % 3 == 0)
    assert len(set(idx.tolist())) > 40  # uniform with replacement over 300 rows
    c = memory.sample(64, np.random.default_rng(1))
    assert not torch.equal(c[0], a[0])


def test_state_dict_round_trip() -> None:
    memory = ReplayMemory(100, DIM)
    memory.add(*transitions(0, 130))  # wrapped
    sd = memory.state_dict()
    assert len(sd["obs"]) == 100 and sd["obs"].dtype == np.float32
    restored = ReplayMemory(100, DIM)
    restored.load_state_dict(sd)
    assert len(restored) == 100
    for x, y in zip(
        memory.sample(32, np.random.default_rng(5)),
        restored.sample(32, np.random.default_rng(5)),
        strict=True,
    ):
        assert torch.equal(x, y)
    memory.add(*transitions(500, 3))
    restored.add(*transitions(500, 3))
    for key, value in memory.state_dict().items():
        np.testing.assert_array_equal(value, restored.state_dict()[key])

    partial = ReplayMemory(100, DIM)
    partial.add(*transitions(0, 7))
    again = ReplayMemory(100, DIM)
    again.load_state_dict(partial.state_dict())
    assert len(again) == 7 and again.nbytes <= partial.nbytes
    with pytest.raises(ValueError, match="capacity"):
        ReplayMemory(50, DIM).load_state_dict(sd)


def test_shape_errors() -> None:
    memory = ReplayMemory(10, DIM)
    obs, actions, rewards, next_obs, terminated = transitions(0, 4)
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
