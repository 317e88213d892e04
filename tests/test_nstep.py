"""n-step returns: the transitions handed to the replay, by hand; n = 1 passes everything through."""

import numpy as np
import pytest

from paper_repro.learn.nstep import NStepReturns


def step(windows: NStepReturns, t: int, reward: float, terminated=False, truncated=False, active=True):
    """One step of a single env whose obs at time t is [t, t], whose action is t % 6 and which Q_single
    chose (a demonstration) at odd t."""
    obs = np.full((1, 2), float(t), np.float32)
    return windows.push(
        obs, np.array([t % 6]), np.array([reward]), obs + 1.0, np.array([terminated]), np.array([truncated]),
        np.array([active]), np.array([t % 2 == 1]),
    )  # fmt: skip


def test_three_step_returns_and_a_success_by_hand() -> None:
    windows = NStepReturns(num_envs=1, n=3, gamma=0.5)
    assert len(step(windows, 0, 1.0)[0]) == 0 and len(step(windows, 1, 2.0)[0]) == 0  # window filling
    obs, actions, returns, next_obs, terminated, demonstration = step(windows, 2, 3.0)
    assert obs.tolist() == [[0.0, 0.0]] and actions.tolist() == [0] and next_obs.tolist() == [[3.0, 3.0]]
    assert demonstration.tolist() == [False]  # the flag of the first step, whose action is stored
    assert returns.tolist() == [1.0 + 0.5 * 2.0 + 0.25 * 3.0] and terminated.tolist() == [False]
    # A success at t = 3: the full window (s1) and the two shorter ones (s2, s3), all terminal, s' = s4.
    obs, actions, returns, next_obs, terminated, demonstration = step(windows, 3, 4.0, terminated=True)
    assert obs[:, 0].tolist() == [1.0, 2.0, 3.0] and actions.tolist() == [1, 2, 3]
    assert demonstration.tolist() == [True, False, True]
    assert returns == pytest.approx([2.0 + 0.5 * 3.0 + 0.25 * 4.0, 3.0 + 0.5 * 4.0, 4.0])
    assert terminated.all() and (next_obs == 4.0).all()
    assert len(step(windows, 10, 1.0)[0]) == 0  # the next episode starts with an empty window


def test_a_truncation_drops_the_shorter_returns_and_idle_envs_wait() -> None:
    windows = NStepReturns(num_envs=1, n=2, gamma=0.9)
    step(windows, 0, 1.0)
    assert len(step(windows, 1, 1.0, active=False)[0]) == 0  # an env that did not step stores nothing
    obs, _, returns, _, terminated, _ = step(windows, 1, 2.0, truncated=True)
    assert obs[:, 0].tolist() == [0.0] and returns == pytest.approx([1.0 + 0.9 * 2.0]) and not terminated[0]
    assert len(step(windows, 5, 1.0)[0]) == 0  # s1's one-step remainder was dropped with the window


def test_one_step_passes_every_transition_through() -> None:
    windows = NStepReturns(num_envs=1, n=1, gamma=0.99)
    for t, reward in enumerate([0.5, -0.25]):
        obs, actions, returns, next_obs, terminated, demonstration = step(windows, t, reward)
        assert (
            obs[:, 0].tolist() == [t] and returns.tolist() == [reward] and next_obs[:, 0].tolist() == [t + 1]
        )
        assert demonstration.tolist() == [t % 2 == 1]


def test_state_dict_round_trip() -> None:
    a, b = NStepReturns(1, 3, 0.9), NStepReturns(1, 3, 0.9)
    step(a, 0, 1.0)
    step(a, 1, 2.0)
    b.load_state_dict(a.state_dict())
    for windows in (a, b):
        assert step(windows, 2, 3.0)[2] == pytest.approx([1.0 + 0.9 * 2.0 + 0.81 * 3.0])
    with pytest.raises(ValueError, match="n_step"):
        NStepReturns(1, 0, 0.9)
