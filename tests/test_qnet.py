"""The fast DQN update (eq. 4) equals the plain autograd reference; stats, checkpoints, settings."""

import copy
import io
import itertools
import math

import pytest
import torch

from paper_repro.learn.qnet import (
    DQNLearner,
    QNetwork,
    UpdateSettings,
    reference_optimizer,
    reference_update,
)

N_IN, N_ACT, BATCH = 36, 36, 64


@pytest.fixture(autouse=True)
def one_torch_thread():
    """Tiny nets: one intra-op thread keeps these tests fast even on a busy 2-core machine."""
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(previous)


def make_batch(gen: torch.Generator, batch: int = BATCH, float_terminal: bool = False):
    terminated = torch.rand(batch, generator=gen) < 0.3
    terminated[:2] = torch.tensor([True, False])  # both kinds always present
    return (
        torch.randn(batch, N_IN, generator=gen),
        torch.randint(0, N_ACT, (batch,), generator=gen),
        10.0 * torch.randn(batch, generator=gen),  # large TD errors: the clip case really clips
        torch.randn(batch, N_IN, generator=gen),
        terminated.float() if float_terminal else terminated,
    )


def reference_copy(learner: DQNLearner, settings: UpdateSettings):
    online = QNetwork(N_IN, N_ACT)
    online.load_state_dict(learner.online.state_dict())
    target = copy.deepcopy(online)
    return online, target, reference_optimizer(online, settings)


def assert_nets_close(fast: torch.nn.Module, ref: torch.nn.Module) -> None:
    for (name, p_fast), p_ref in zip(fast.state_dict().items(), ref.state_dict().values(), strict=True):
        torch.testing.assert_close(p_fast, p_ref, rtol=1e-5, atol=1e-6, msg=name)


@pytest.mark.parametrize(
    ("loss", "double_dqn", "grad_clip", "alpha"),
    list(itertools.product(("mse", "huber"), (False, True), (None, 0.1), (0.0, 0.5))),
)
def test_fast_update_equals_reference(
    loss: str, double_dqn: bool, grad_clip: float | None, alpha: float
) -> None:
    """Every combination of loss, target, clipping and the CQL(H) term (alpha > 0)."""
    settings = UpdateSettings(
        loss=loss, double_dqn=double_dqn, grad_clip=grad_clip, huber_delta=2.0, conservative_alpha=alpha
    )
    torch.manual_seed(0)
    learner = DQNLearner(N_IN, N_ACT, settings=settings)
    online, target, optimizer = reference_copy(learner, settings)
    gen = torch.Generator().manual_seed(1)
    for step in range(6):
        if step == 3:  # theta^- <- theta, on both sides
            learner.sync_target()
            target.load_state_dict(online.state_dict())
        batch = make_batch(gen, float_terminal=step % 2 == 1)
        ref_stats = reference_update(online, target, optimizer, batch, settings)
        learner.update(*batch)
        stats = learner.pop_stats()
        if grad_clip is not None:
            assert ref_stats["grad_norm"] > 2 * grad_clip  # the clipping is exercised
        for key, value in ref_stats.items():
            assert stats[key] == pytest.approx(value, rel=1e-5, abs=1e-6), key
        assert_nets_close(learner.online, online)
        assert_nets_close(learner.target, target)


def test_fast_update_equals_reference_over_many_steps() -> None:
    """Float32 agreement does not drift over a longer run (20 steps, target synced every 5)."""
    settings = UpdateSettings()
    torch.manual_seed(2)
    learner = DQNLearner(N_IN, N_ACT, settings=settings)
    online, target, optimizer = reference_copy(learner, settings)
    gen = torch.Generator().manual_seed(3)
    for step in range(20):
        if step % 5 == 0:
            learner.sync_target()
            target.load_state_dict(online.state_dict())
        batch = make_batch(gen)
        reference_update(online, target, optimizer, batch, settings)
        learner.update(*batch)
    assert_nets_close(learner.online, online)


def test_terminal_rows_do_not_bootstrap() -> None:
    """With every row terminal the target is r: the next observations do not matter."""
    gen = torch.Generator().manual_seed(4)
    obs, actions, rewards, next_obs, _ = make_batch(gen)
    done = torch.ones(BATCH, dtype=torch.bool)
    results = []
    for nxt in (next_obs, 100.0 * torch.randn(BATCH, N_IN, generator=gen)):
        torch.manual_seed(5)
        learner = DQNLearner(N_IN, N_ACT)
        learner.update(obs, actions, rewards, nxt, done)
        results.append(learner.state_dict()["online"])
    assert torch.equal(results[0], results[1])


def test_state_dict_round_trip_continues_bit_identically() -> None:
    settings = UpdateSettings(loss="huber", double_dqn=True, grad_clip=1.0)
    gen = torch.Generator().manual_seed(6)
    batches = [make_batch(gen) for _ in range(6)]
    torch.manual_seed(7)
    straight = DQNLearner(N_IN, N_ACT, settings=settings)
    torch.manual_seed(7)
    first = DQNLearner(N_IN, N_ACT, settings=settings)
    for i, batch in enumerate(batches):
        straight.update(*batch)
        if i == 2:
            straight.sync_target()
    for batch in batches[:3]:
        first.update(*batch)
    first.sync_target()
    buffer = io.BytesIO()
    torch.save(first.state_dict(), buffer)
    buffer.seek(0)
    torch.manual_seed(8)  # other initial weights: everything must come from the checkpoint
    resumed = DQNLearner(N_IN, N_ACT, settings=settings)
    resumed.load_state_dict(torch.load(buffer, weights_only=True))
    for batch in batches[3:]:
        resumed.update(*batch)
    for key, value in straight.state_dict().items():
        if isinstance(value, torch.Tensor):
            assert torch.equal(value, resumed.state_dict()[key]), key
        else:
            assert value == resumed.state_dict()[key], key


def test_load_state_dict_rejects_other_architecture() -> None:
    sd = DQNLearner(N_IN, N_ACT).state_dict()
    with pytest.raises(ValueError, match="arch"):
        DQNLearner(N_IN, N_ACT, hidden=(32, 32)).load_state_dict(sd)


def test_pop_stats_match_hand_computation() -> None:
    torch.manual_seed(9)
    gamma = 0.9
    learner = DQNLearner(N_IN, N_ACT, settings=UpdateSettings(gamma=gamma))
    net = QNetwork(N_IN, N_ACT)
    net.load_state_dict(learner.online.state_dict())
    obs, actions, rewards, next_obs, terminated = make_batch(torch.Generator().manual_seed(10))

    q = net(obs)
    q_sa = q[torch.arange(BATCH), actions]
    with torch.no_grad():
        bootstrap = torch.where(terminated, 0.0, net(next_obs).max(dim=1).values)
    td = q_sa - (rewards + gamma * bootstrap)
    loss = (td**2).mean()  # eq. 4, batch mean, no 0.5
    loss.backward()
    grad_norm = math.sqrt(sum(float((p.grad**2).sum()) for p in net.parameters()))

    learner.update(obs, actions, rewards, next_obs, terminated)
    stats = learner.pop_stats()
    assert stats["updates"] == 1
    assert stats["td_loss"] == pytest.approx(loss.item(), rel=1e-5)
    assert stats["q_mean"] == pytest.approx(q_sa.mean().item(), rel=1e-5, abs=1e-6)
    assert stats["q_max"] == pytest.approx(q.max().item(), rel=1e-6)
    assert stats["grad_norm"] == pytest.approx(grad_norm, rel=1e-5)

    empty = learner.pop_stats()  # reset by the pop
    assert empty["updates"] == 0 and math.isnan(empty["td_loss"])


def test_pop_stats_average_over_updates() -> None:
    torch.manual_seed(11)
    settings = UpdateSettings()
    learner = DQNLearner(N_IN, N_ACT, settings=settings)
    online, target, optimizer = reference_copy(learner, settings)
    gen = torch.Generator().manual_seed(12)
    per_step = []
    for _ in range(3):
        batch = make_batch(gen)
        per_step.append(reference_update(online, target, optimizer, batch, settings))
        learner.update(*batch)
    stats = learner.pop_stats()
    assert stats["updates"] == 3
    for key in per_step[0]:
        assert stats[key] == pytest.approx(sum(s[key] for s in per_step) / 3, rel=1e-5), key


def test_learner_init_and_q_values() -> None:
    torch.manual_seed(13)
    a = DQNLearner(N_IN, N_ACT)
    torch.manual_seed(13)
    b = DQNLearner(N_IN, N_ACT)
    assert torch.equal(a.state_dict()["online"], b.state_dict()["online"])  # seeded by the caller
    assert_nets_close(a.target, a.online)  # theta^- = theta at the start (Algorithm 1)
    obs = torch.randn(5, N_IN)
    q = a.q_values(obs)
    assert q.shape == (5, N_ACT) and not q.requires_grad
    assert torch.equal(q, a.online(obs))


def test_update_rejects_bad_shapes() -> None:
    learner = DQNLearner(N_IN, N_ACT)
    obs, actions, rewards, next_obs, terminated = make_batch(torch.Generator().manual_seed(14))
    with pytest.raises(ValueError, match="obs"):
        learner.update(obs[:, :5], actions, rewards, next_obs, terminated)
    with pytest.raises(ValueError, match="actions"):
        learner.update(obs, actions[:3], rewards, next_obs, terminated)
    with pytest.raises(ValueError, match="int64"):
        learner.update(obs, actions.int(), rewards, next_obs, terminated)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"loss": "l1"}, "loss"),
        ({"gamma": 1.5}, "gamma"),
        ({"lr": 0.0}, "lr"),
        ({"huber_delta": -1.0}, "huber_delta"),
        ({"grad_clip": 0.0}, "grad_clip"),
        ({"adam_betas": (0.9, 1.0)}, "adam_betas"),
        ({"adam_eps": -1.0}, "adam_eps"),
    ],
)
def test_settings_validation(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        UpdateSettings(**kwargs)


def test_settings_defaults_are_table_2() -> None:
    s = UpdateSettings()
    assert (s.gamma, s.lr, s.loss, s.double_dqn, s.grad_clip) == (0.999, 1e-3, "mse", False, None)
    with pytest.raises(ValueError, match="'mse', 'huber'"):
        UpdateSettings(loss="l2")


@pytest.mark.parametrize("hidden", [(), (16,), (32, 16, 8)])
def test_other_architectures_and_batch_sizes(hidden: tuple[int, ...]) -> None:
    settings = UpdateSettings(double_dqn=True)
    torch.manual_seed(15)
    learner = DQNLearner(N_IN, N_ACT, hidden=hidden, settings=settings)
    online = QNetwork(N_IN, N_ACT, hidden)
    online.load_state_dict(learner.online.state_dict())
    target = copy.deepcopy(online)
    optimizer = reference_optimizer(online, settings)
    gen = torch.Generator().manual_seed(16)
    for batch_size in (64, 16, 64):  # the work buffers follow the batch size
        batch = make_batch(gen, batch=batch_size)
        reference_update(online, target, optimizer, batch, settings)
        learner.update(*batch)
    assert_nets_close(learner.online, online)
