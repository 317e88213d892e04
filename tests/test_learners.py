"""The fast DQN update (eq. 4 and the workflow's terms) equals the plain autograd reference; the terms
beyond it run on the reference (each written once); statistics, checkpoints, the shared learner
interface."""

import copy
import dataclasses
import io
import itertools
import math

import numpy as np
import pytest
import torch

from paper_repro.learn.fast_factored import FactoredFastLearner
from paper_repro.learn.fast_update import FastLearner
from paper_repro.learn.learner import UPDATE_STATS
from paper_repro.learn.networks import (
    PRIORS,
    FactoredResidual,
    PairPrior,
    QNetwork,
    ResidualQNetwork,
    action_gaps,
    reference_optimizer,
    residual_network,
)
from paper_repro.learn.reference_update import ReferenceLearner, reference_update
from paper_repro.learn.settings import UpdateSettings
from paper_repro.learn.updates import learner_class

N_IN, N_ACT, BATCH = 36, 36, 64
# Eq. 4 with Table 2 (no Huber loss, double DQN, clipping, n-step returns): what each test below changes
# starts from it, so that it exercises only what it names (UpdateSettings() is the calibrated default).
EQ4 = UpdateSettings(gamma=0.999, lr=1e-3, loss="mse", double_dqn=False, grad_clip=None, n_step=1)


def eq4(**changes) -> UpdateSettings:
    return dataclasses.replace(EQ4, **changes)


@pytest.fixture(autouse=True)
def one_torch_thread():
    """Tiny nets: one intra-op thread keeps these tests fast even on a busy 2-core machine."""
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(previous)


def make_batch(
    gen: torch.Generator,
    batch: int = BATCH,
    float_terminal: bool = False,
    n_in: int = N_IN,
    n_act: int = N_ACT,
):
    terminated = torch.rand(batch, generator=gen) < 0.3
    terminated[:2] = torch.tensor([True, False])  # both kinds always present
    return (
        torch.randn(batch, n_in, generator=gen),
        torch.randint(0, n_act, (batch,), generator=gen),
        10.0 * torch.randn(batch, generator=gen),  # large TD errors: the clip case really clips
        torch.randn(batch, n_in, generator=gen),
        terminated.float() if float_terminal else terminated,
    )


def reference_copy(learner: FastLearner, settings: UpdateSettings):
    online = QNetwork(N_IN, N_ACT, dueling=learner.dueling)
    online.load_state_dict(learner.online.state_dict())
    target = copy.deepcopy(online)
    return online, target, reference_optimizer(online, settings)


def assert_nets_close(fast: torch.nn.Module, ref: torch.nn.Module) -> None:
    for (name, p_fast), p_ref in zip(fast.state_dict().items(), ref.state_dict().values(), strict=True):
        torch.testing.assert_close(p_fast, p_ref, rtol=1e-5, atol=1e-6, msg=name)


@pytest.mark.parametrize(
    ("loss", "double_dqn", "grad_clip"), list(itertools.product(("mse", "huber"), (False, True), (None, 0.1)))
)
def test_fast_update_equals_reference(loss: str, double_dqn: bool, grad_clip: float | None) -> None:
    """Every combination of loss, target and clipping."""
    settings = eq4(loss=loss, double_dqn=double_dqn, grad_clip=grad_clip, huber_delta=2.0)
    torch.manual_seed(0)
    learner = FastLearner(N_IN, N_ACT, settings=settings)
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


@pytest.mark.parametrize("n_step", [2, 5])
def test_fast_update_equals_reference_with_n_step_returns(n_step: int) -> None:
    """The bootstrap discount gamma^n."""
    settings = eq4(gamma=0.9, n_step=n_step, double_dqn=True)
    torch.manual_seed(22)
    learner = FastLearner(N_IN, N_ACT, settings=settings)
    online, target, optimizer = reference_copy(learner, settings)
    gen = torch.Generator().manual_seed(23)
    for _ in range(4):
        batch = make_batch(gen)
        ref_stats = reference_update(online, target, optimizer, batch, settings)
        learner.update(*batch)
        assert learner.pop_stats()["td_loss"] == pytest.approx(ref_stats["td_loss"], rel=1e-5)
    assert_nets_close(learner.online, online)
    one_step = eq4(gamma=0.9**n_step)  # gamma^n on the bootstrap is all that n changes
    obs, actions, rewards, next_obs, terminated = make_batch(gen)
    losses = []
    for s in (eq4(gamma=0.9, n_step=n_step), one_step):
        torch.manual_seed(24)
        fresh = FastLearner(N_IN, N_ACT, settings=s)
        fresh.update(obs, actions, rewards, next_obs, terminated)
        losses.append(fresh.pop_stats()["td_loss"])
    assert losses[0] == pytest.approx(losses[1], rel=1e-6)


BEYOND_THE_FAST_UPDATE = {  # each term the screens tried beyond the workflow's tables, and its key
    "conservative_alpha": (eq4(conservative_alpha=0.7), False),
    "conservative_data": (eq4(conservative_alpha=0.7, conservative_data="demonstrations"), False),
    "demo_margin_weight": (eq4(demo_margin_weight=0.5), False),
    "bcq_threshold": (eq4(bcq_threshold=0.3), False),
    "advantage_alpha": (eq4(advantage_alpha=0.5), False),
    "kickstart_weight": (eq4(kickstart_weight=0.05), False),
    "dueling": (EQ4, True),
}


@pytest.mark.parametrize("term", BEYOND_THE_FAST_UPDATE)
def test_a_term_beyond_the_fast_update_runs_on_the_reference(term: str) -> None:
    """``update: fast`` runs an experiment with a term the hand-written update does not implement on the
    reference update, where the term is written (once); the fast learner itself refuses it, naming it."""
    settings, dueling = BEYOND_THE_FAST_UPDATE[term]
    assert learner_class("fast", settings, dueling) is ReferenceLearner
    assert learner_class("reference", settings, dueling) is ReferenceLearner
    assert FastLearner.unimplemented(settings, dueling)[-1] == term
    if term != "kickstart_weight":  # a teacher is checked before the update is built
        with pytest.raises(ValueError, match=f"does not implement .*{term}: use update: reference"):
            FastLearner(N_IN, N_ACT, settings=settings, dueling=dueling)


def test_the_workflows_terms_run_on_the_fast_update() -> None:
    for settings in (UpdateSettings(), EQ4, eq4(residual_l2=1.0, residual_l2_centred=True)):
        assert learner_class("fast", settings) is FastLearner
    with pytest.raises(ValueError, match="update must be one of"):
        learner_class("quick", EQ4)


def test_the_conservative_term_keeps_the_untaken_actions_below_the_taken_ones() -> None:
    """CQL(H) (Kumar et al. 2020) on the reference: trained on the same batches, the gap between
    logsumexp_a Q(s, a) and Q(s, a_data) shrinks with the term and not without it."""
    gen = torch.Generator().manual_seed(30)
    obs, actions, rewards, next_obs, terminated = make_batch(gen, batch=32)
    gaps = []
    for alpha in (0.0, 1.0):
        torch.manual_seed(31)
        learner = ReferenceLearner(N_IN, N_ACT, settings=eq4(lr=1e-2, conservative_alpha=alpha))
        for _ in range(100):
            learner.update(obs, actions, rewards.clamp(-1, 1), next_obs, torch.ones(32, dtype=torch.bool))
        q = learner.q_values(obs)
        gaps.append((torch.logsumexp(q, dim=1) - q.gather(1, actions[:, None]).squeeze(1)).mean().item())
    assert gaps[1] < gaps[0] - 1.0


def pair_prior(kind: str = "advantages", seed: int = 50, num_robots: int = 2) -> PairPrior:
    """A prior over N_IN = 2 robots x 3 frames x 6 and N_ACT = 36 (or ``num_robots`` x 18 and 6 **
    ``num_robots``), its Q_single reading each robot's last two frames."""
    torch.manual_seed(seed)
    return PairPrior(QNetwork(12, 6, (8,)), num_robots=num_robots, frames=3, frame_size=6, kind=kind)


def assert_same_update(fast: FastLearner, reference: ReferenceLearner, batch: tuple) -> None:
    """One update of each learner on ``batch``: the same statistics and online weights (float32)."""
    fast.update(*batch), reference.update(*batch)
    fast_stats, reference_stats = fast.pop_stats(), reference.pop_stats()
    for key in UPDATE_STATS:
        assert fast_stats[key] == pytest.approx(reference_stats[key], rel=1e-5, abs=1e-6), key
    assert_nets_close(fast.online, reference.online)


def with_robot_values(batch: tuple, pair: PairPrior, gen: torch.Generator) -> tuple:
    """``batch`` with demonstrations (half the rows, where it has none) and the robots' Q_single values of
    s and s' that the replay memory keeps for a prior or a teacher."""
    obs, actions, rewards, next_obs, terminated, *demonstration = batch
    flags = demonstration[0] if demonstration else torch.rand(len(obs), generator=gen) < 0.5
    values = pair.robot_values(obs), pair.robot_values(next_obs)
    return obs, actions, rewards, next_obs, terminated, flags, *values


@pytest.mark.parametrize(
    ("pull", "double_dqn", "num_robots", "over"),
    [
        *itertools.product([(0.0, False), (0.5, False), (0.5, True)], [False, True], [2], ["team"]),
        ((0.5, True), True, 3, "team"),
        *itertools.product([(0.0, False), (0.5, True)], [False, True], [3], ["pairs"]),
        ((0.5, True), True, 4, "pairs"),
        ((0.5, True), True, 3, "robots"),
    ],
)
def test_fast_update_equals_reference_with_a_residual_q_multi(
    pull: tuple[float, bool], double_dqn: bool, num_robots: int, over: str
) -> None:
    """Q_multi = P + R: the prior in every Q of the step (online, target, double DQN's argmax), the L2
    term on R (``pull``: its weight and whether it is centred); both learners start from R = 0 and stay
    equal, also for three robots (216 joint actions, beyond the paper), and with R a sum over the pairs of
    three and four robots or over three robots (``over``). Adam's epsilon is 1e-6: R's output layer starts
    at zero, so in the second step some first-layer gradients are float noise (1e-9 against 1e-5), and
    Adam's division by their own RMS would turn the two paths' rounding into visible differences."""
    residual_l2, centred = pull
    settings = eq4(
        residual_l2=residual_l2, residual_l2_centred=centred, double_dqn=double_dqn, grad_clip=5.0,
        adam_eps=1e-6, residual_over=over,
    )  # fmt: skip
    prior = pair_prior(num_robots=num_robots)
    learners = []
    for kind in (learner_class("fast", settings), ReferenceLearner):
        torch.manual_seed(51)
        learners.append(kind(prior.n_inputs, prior.n_actions, settings=settings, prior=prior))
    fast, reference = learners
    assert isinstance(fast, FactoredFastLearner) == (over != "team")
    gen = torch.Generator().manual_seed(52)
    for step in range(5):
        if step == 2:
            fast.sync_target(), reference.sync_target()
        batch = with_robot_values(make_batch(gen, n_in=prior.n_inputs, n_act=prior.n_actions), prior, gen)
        assert_same_update(fast, reference, batch)
    assert fast.online.linear_blocks()[-1].weight.abs().max() > 0  # R has left zero
    for learner in (fast, reference):
        with pytest.raises(ValueError, match="robot_values"):
            learner.update(*batch[:6])


@pytest.mark.parametrize(("num_robots", "over"), [(3, "pairs"), (4, "pairs"), (3, "robots")])
def test_a_factored_residual_by_hand(num_robots: int, over: str) -> None:
    """R(S, a_1..a_N) = sum over the groups of the shared network on the group's frames (in robot order),
    at the group's actions (a_i * 6 + a_j for a pair), for every joint action of a few random states."""
    size = {"pairs": 2, "robots": 1}[over]
    torch.manual_seed(58)
    residual = residual_network(num_robots * 18, 6**num_robots, (8,), False, over, num_robots)
    assert isinstance(residual, FactoredResidual) and residual.n_inputs == num_robots * 18
    obs = torch.randn(4, num_robots * 18, generator=torch.Generator().manual_seed(59))
    frames = obs.view(4, num_robots, 18)
    wanted = torch.zeros(4, *(6,) * num_robots)
    with torch.no_grad():
        for group in itertools.combinations(range(num_robots), size):
            table = residual.net(torch.cat([frames[:, k] for k in group], dim=1)).view(4, *(6,) * size)
            for joint in itertools.product(range(6), repeat=num_robots):
                wanted[(slice(None), *joint)] += table[(slice(None), *(joint[k] for k in group))]
        torch.testing.assert_close(residual(obs), wanted.view(4, -1))
    with pytest.raises(ValueError, match="not one over groups of 2 of 3 robots"):
        FactoredResidual(QNetwork(35, 36, (8,)), 3, 2)
    with pytest.raises(ValueError, match="residual_over must be one of"):
        eq4(residual_over="triples")
    with pytest.raises(ValueError, match="residual_over needs the prior"):
        FastLearner(N_IN, N_ACT, settings=eq4(residual_over="pairs"))
    with pytest.raises(ValueError, match="learner_class picks the fast learner"):
        FastLearner(N_IN, N_ACT, settings=eq4(residual_over="pairs"), prior=pair_prior())


def test_with_two_robots_the_pairs_residual_is_the_teams() -> None:
    """With two robots R over the one pair is the team's network: from the same torch seed both start
    from the same weights and make the same updates, bit for bit on the reference update, to float32
    round-off on the fast ones (the factored one adds P's terms in another order)."""
    prior = pair_prior(num_robots=2)
    learners = {}
    for over in ("team", "pairs"):
        settings = eq4(
            residual_l2=0.5, residual_l2_centred=True, double_dqn=True, residual_over=over, grad_clip=5.0,
            adam_eps=1e-6,
        )  # fmt: skip
        for update in ("fast", "reference"):
            torch.manual_seed(60)
            kind = learner_class(update, settings)
            learners[over, update] = kind(prior.n_inputs, prior.n_actions, settings=settings, prior=prior)
    gen = torch.Generator().manual_seed(61)
    for _ in range(4):
        batch = with_robot_values(make_batch(gen, n_in=prior.n_inputs, n_act=prior.n_actions), prior, gen)
        for learner in learners.values():
            learner.update(*batch)
        stats = {key: learner.pop_stats() for key, learner in learners.items()}
        assert stats["team", "reference"] == stats["pairs", "reference"]
        for key in UPDATE_STATS:
            assert stats["pairs", "fast"][key] == pytest.approx(
                stats["team", "fast"][key], rel=1e-5, abs=1e-6
            )
    weights = [
        learners["team", "reference"].online.state_dict(),
        learners["pairs", "reference"].online.state_dict(),
    ]
    for mine, theirs in zip(*(w.values() for w in weights), strict=True):
        assert torch.equal(mine, theirs)
    assert_nets_close(learners["pairs", "fast"].online.net, learners["team", "fast"].online)
    obs = batch[0]
    with torch.no_grad():
        team, pairs = (learners[over, "reference"].policy_network()(obs) for over in ("team", "pairs"))
    assert torch.equal(team, pairs)


def test_pair_prior_by_hand() -> None:
    """P(S, a1 * 6 + a2) of each kind on a hand-built Q_single (Q_k(a) = the robot's last frame's a-th
    number) and a hand-built state; every kind is greedy at (argmax Q_1, argmax Q_2)."""
    q_single = QNetwork(6, 6, ())
    with torch.no_grad():
        q_single.layers[0].weight.copy_(torch.eye(6)), q_single.layers[0].bias.zero_()
    q1 = torch.tensor([0.1, 0.5, 0.2, 0.0, 0.3, 0.4])
    q2 = torch.tensor([0.6, 0.1, 0.0, 0.7, 0.2, 0.3])
    obs = torch.cat([torch.zeros(12), q1, torch.zeros(12), q2])[None]  # robot 1's 3 frames, robot 2's
    sums = (q1[:, None] + q2[None, :]).flatten()
    advantages = ((q1 - 0.5)[:, None] + (q2 - 0.7)[None, :]).flatten()  # max 0.5 and 0.7
    kinds = (
        ("sum", sums),
        ("mean", sums / 2),
        ("mean_advantages", advantages + 0.6),
        ("advantages", advantages),
    )
    for kind, wanted in kinds:
        prior = PairPrior(q_single, num_robots=2, frames=3, frame_size=6, kind=kind)
        p = prior(obs)
        torch.testing.assert_close(p[0], wanted)
        torch.testing.assert_close(prior.robot_values(obs)[0], torch.cat([q1, q2]))
        assert torch.equal(prior.combine(prior.robot_values(obs)), p)
        assert p[0, 1 * 6 + 3] == pytest.approx(wanted[9]) and int(p.argmax()) == 1 * 6 + 3
        assert not p.requires_grad
    with pytest.raises(ValueError, match="kind"):
        PairPrior(q_single, 2, 3, 6, "max")
    with pytest.raises(ValueError, match="Q_single reads 6 inputs"):
        PairPrior(q_single, 2, 3, 4, "sum")


@pytest.mark.parametrize("kind", PRIORS)
def test_the_fast_update_combines_the_prior_as_pair_prior_does(kind: str) -> None:
    """The fast update's P of s and s' (both halves in one pass, into its buffers) is PairPrior.combine
    of each, bit for bit: tied values and signed zeros included."""
    prior = pair_prior(kind)
    learner = FastLearner(N_IN, N_ACT, settings=eq4(), prior=prior)
    values = torch.randn(2, BATCH, 12, generator=torch.Generator().manual_seed(57))
    values[:, ::3, 1] = values[:, ::3, 4]  # a robot's tied Q_single values
    values[:, ::5, :6], values[:, ::7, 6:] = 0.0, -0.0
    learner._alloc(BATCH)
    learner._combine_prior(values[0], values[1])
    for half, p in zip(values, (learner._p_s, learner._p_next), strict=True):
        wanted = prior.combine(half)
        assert torch.equal(p, wanted) and torch.equal(p.signbit(), wanted.signbit())


def test_a_residual_learner_starts_at_its_prior() -> None:
    """R's output layer starts at zero in both learners (the dueling value output too), so Q_multi = P and
    its greedy joint action is the pair's; the policy network is P + R and follows R's weights."""
    prior = pair_prior("sum")
    obs = torch.randn(256, N_IN, generator=torch.Generator().manual_seed(53))
    with torch.no_grad():
        q = prior.q_single(obs.view(256, 2, 3, 6)[:, :, 1:].reshape(512, 12)).view(256, 2, 6)
    pair = q[:, 0].argmax(dim=1) * 6 + q[:, 1].argmax(dim=1)
    for kind, dueling in ((FastLearner, False), (ReferenceLearner, False), (ReferenceLearner, True)):
        learner = kind(N_IN, N_ACT, settings=eq4(), dueling=dueling, prior=prior)
        policy = learner.policy_network()
        assert isinstance(policy, ResidualQNetwork)
        with torch.no_grad():
            assert torch.equal(policy(obs), prior(obs))
            assert torch.equal(learner.target(obs), torch.zeros(256, 36))
        assert torch.equal(learner.q_values(obs).argmax(dim=1), pair)
        gen = torch.Generator().manual_seed(54)
        learner.update(*with_robot_values(make_batch(gen), prior, gen))
        with torch.no_grad():
            assert torch.equal(policy(obs), prior(obs) + learner.online(obs))
            assert not torch.equal(policy(obs), prior(obs))
    with pytest.raises(ValueError, match="regress"):
        learner.regress(obs, torch.zeros(256, 36), steps=1, batch_size=4, rng=np.random.default_rng(0))
    with pytest.raises(ValueError, match="residual_l2 needs the prior"):
        FastLearner(N_IN, N_ACT, settings=eq4(residual_l2=1.0))
    with pytest.raises(ValueError, match="the prior maps 36 inputs"):
        FastLearner(N_IN + 1, N_ACT, prior=prior)


@pytest.mark.parametrize("num_robots", [2, 3, 4])
def test_the_factored_updates_argmax_and_gap_are_torchs_on_ties(num_robots: int) -> None:
    """The factored fast update's two-level argmax over the joint actions returns torch.argmax's first
    index, and its action gap topk's, on tables with ties: the best value twice in one first level, in
    two, everywhere, and a single best."""
    prior = pair_prior(num_robots=num_robots)
    learner = FactoredFastLearner(
        prior.n_inputs, prior.n_actions, settings=eq4(residual_over="pairs"), prior=prior
    )
    b, actions = 8, prior.n_actions
    learner._alloc(b)
    q = torch.randn(b, actions, generator=torch.Generator().manual_seed(63)).round(decimals=1)
    q[0, [5, actions - 3]] = 9.0  # two bests in different first levels
    q[1, [actions - 2, actions - 1]] = 9.0  # in the last one
    q[2] = 1.0  # every action ties
    q[3, [1, 2]] = 9.0  # in the first level, next to each other
    learner._best_joint(q.t().contiguous(), second=True)
    assert torch.equal(learner._best_row[0], q.argmax(dim=1))
    assert torch.equal(learner._q_best_row[0], q.amax(dim=1))
    torch.testing.assert_close(learner._q_best_row[0] - learner._q_second_row[0], action_gaps(q))


@pytest.mark.parametrize("over", ["pairs", "robots"])
def test_a_factored_residual_starts_at_the_teams_greedy_joint_action(over: str) -> None:
    """R over the pairs (or the robots) of three robots starts at zero in both learners: Q_multi = P, and
    its greedy joint action is each robot's Q_single's on every state."""
    prior = pair_prior(num_robots=3)
    obs = torch.randn(256, prior.n_inputs, generator=torch.Generator().manual_seed(62))
    with torch.no_grad():
        q = prior.q_single(obs.view(256, 3, 3, 6)[:, :, 1:].reshape(768, 12)).view(256, 3, 6)
    team = (q.argmax(dim=2) * torch.tensor([36, 6, 1])).sum(dim=1)
    for kind in (FactoredFastLearner, ReferenceLearner):
        learner = kind(prior.n_inputs, prior.n_actions, settings=eq4(residual_over=over), prior=prior)
        with torch.no_grad():
            assert torch.equal(learner.policy_network()(obs), prior(obs))
        assert torch.equal(learner.q_values(obs).argmax(dim=1), team)


def test_the_l2_term_keeps_the_residual_near_zero() -> None:
    """Trained on the same batches, R moves less from zero with the L2 term than without it."""
    prior = pair_prior()
    gen = torch.Generator().manual_seed(55)
    batches = [with_robot_values(make_batch(gen), prior, gen) for _ in range(30)]
    obs = torch.cat([b[0] for b in batches])
    sizes = []
    for residual_l2 in (0.0, 20.0):
        torch.manual_seed(56)
        learner = FastLearner(N_IN, N_ACT, settings=eq4(lr=3e-3, residual_l2=residual_l2), prior=prior)
        for batch in batches:
            learner.update(*batch)
        with torch.no_grad():
            sizes.append(learner.online(obs).square().mean().item())
    assert sizes[1] < sizes[0] / 3


def test_the_centred_l2_term_pulls_only_how_r_ranks_the_actions() -> None:
    """Terminal rows paying 1, one action per state: the plain L2 term holds R's mean over the joint
    actions near zero (R rises on the taken action only), the centred one leaves it free and holds R flat
    across the actions instead; both fit Q(s, a) = 1 on the taken action within the term's pull."""
    prior = pair_prior()
    gen = torch.Generator().manual_seed(57)
    obs = torch.randn(BATCH, N_IN, generator=gen)
    actions = torch.randint(0, N_ACT, (BATCH,), generator=gen)
    batch = with_robot_values(
        (obs, actions, torch.ones(BATCH), obs, torch.ones(BATCH, dtype=torch.bool)), prior, gen
    )
    means, spreads = {}, {}
    for centred in (False, True):
        torch.manual_seed(58)
        settings = eq4(lr=3e-3, residual_l2=1.0, residual_l2_centred=centred)
        learner = FastLearner(N_IN, N_ACT, settings=settings, prior=prior)
        for _ in range(300):
            learner.update(*batch)
        with torch.no_grad():
            r = learner.online(obs)
            q_sa = (r + prior(obs)).gather(1, actions[:, None])
        means[centred] = r.mean().item()
        spreads[centred] = (r - r.mean(dim=1, keepdim=True)).square().mean().item()
        assert q_sa.mean().item() == pytest.approx(
            1.0 / (1.0 + 2.0 / N_ACT) if not centred else 1.0, abs=0.01
        )
    assert abs(means[False]) < means[True] / 10 and spreads[True] < spreads[False] / 10
    with pytest.raises(ValueError, match="residual_l2_centred needs residual_l2 > 0"):
        eq4(residual_l2_centred=True)


def test_kickstarting_pulls_q_multi_to_the_pairs_softmax() -> None:
    """On the KL term alone (terminal zero rewards, the TD loss keeps Q(s, a) near 0), softmax(Q / tau)
    approaches the pair's product of softmaxes and the greedy joint action becomes the pair's; at scale 0
    (psi 0, the end of training) the term is gone."""
    settings = eq4(lr=1e-2, kickstart_weight=1.0, kickstart_temperature=0.5)
    teacher = pair_prior("sum", seed=60)
    gen = torch.Generator().manual_seed(61)
    obs, actions, _, next_obs, _ = make_batch(gen, batch=32)
    rewards, terminated = torch.zeros(32), torch.ones(32, dtype=torch.bool)
    batch = with_robot_values((obs, actions, rewards, next_obs, terminated), teacher, gen)
    torch.manual_seed(62)
    learner = ReferenceLearner(N_IN, N_ACT, settings=settings, teacher=teacher)
    with torch.no_grad():
        q1, q2 = teacher.q_single(obs.view(32, 2, 3, 6)[:, :, 1:].reshape(64, 12)).view(32, 2, 6).unbind(1)
    pair = (torch.softmax(q1 / 0.5, 1)[:, :, None] * torch.softmax(q2 / 0.5, 1)[:, None, :]).flatten(1)

    def divergence() -> float:
        student = torch.log_softmax(learner.q_values(obs) / 0.5, dim=1)
        return torch.nn.functional.kl_div(student, pair, reduction="batchmean").item()

    before = divergence()
    for _ in range(300):
        learner.update(*batch)
    assert divergence() < before / 10
    assert torch.equal(learner.q_values(obs).argmax(dim=1), pair.argmax(dim=1))
    nets = []
    for teacher_or_none, scale in ((teacher, 0.0), (None, 1.0)):
        torch.manual_seed(63)
        plain = ReferenceLearner(
            N_IN,
            N_ACT,
            settings=eq4(kickstart_weight=1.0 if teacher_or_none else 0.0),
            teacher=teacher_or_none,
        )
        plain.kickstart_scale = scale
        plain.update(*batch)
        nets.append(plain.online)
    assert_nets_close(*nets)
    with pytest.raises(ValueError, match="kickstart_weight > 0 needs a teacher"):
        ReferenceLearner(N_IN, N_ACT, settings=eq4(kickstart_weight=1.0))


def test_demonstration_terms_vanish_without_demonstrations() -> None:
    """With no row flagged, the demonstration-only CQL(H) term and the margin change nothing."""
    gen = torch.Generator().manual_seed(32)
    batch = make_batch(gen)
    nets = []
    for settings in (
        EQ4,
        eq4(conservative_alpha=1.0, conservative_data="demonstrations", demo_margin_weight=1.0),
    ):
        torch.manual_seed(33)
        learner = ReferenceLearner(N_IN, N_ACT, settings=settings)
        learner.update(*batch, torch.zeros(BATCH, dtype=torch.bool))
        nets.append(learner.online)
    assert_nets_close(*nets)


def test_large_margin_lifts_the_demonstrated_action() -> None:
    """Trained on the margin loss alone (terminal zero rewards), the demonstrated action ends at least
    the margin above every other action of its state (DQfD, Hester et al. 2018)."""
    settings = eq4(lr=1e-2, demo_margin_weight=1.0, demo_margin=0.5)
    torch.manual_seed(34)
    learner = ReferenceLearner(N_IN, N_ACT, settings=settings)
    gen = torch.Generator().manual_seed(35)
    obs, actions, _, next_obs, _ = make_batch(gen, batch=16)
    rewards, terminated = torch.zeros(16), torch.ones(16, dtype=torch.bool)
    for _ in range(400):
        learner.update(obs, actions, rewards, next_obs, terminated, torch.ones(16, dtype=torch.bool))
    q = learner.q_values(obs)
    q_demo = q.gather(1, actions[:, None])
    others = q.scatter(1, actions[:, None], -math.inf)
    assert (q_demo - others.max(dim=1, keepdim=True).values).min() > 0.45


def test_behaviour_cloning_allows_what_the_memory_did() -> None:
    """G of discrete BCQ trained on one action per state allows that action and bans the rest."""
    settings = eq4(lr=1e-2, bcq_threshold=0.3)
    torch.manual_seed(36)
    learner = ReferenceLearner(N_IN, N_ACT, settings=settings)
    gen = torch.Generator().manual_seed(37)
    obs, actions, rewards, next_obs, terminated = make_batch(gen, batch=16)
    assert learner.behaviour.allowed(obs).float().mean() > 0.5  # untrained: close to uniform
    for _ in range(300):
        learner.update(obs, actions, rewards, next_obs, terminated)
    allowed = learner.behaviour.allowed(obs)
    assert torch.equal(allowed, torch.nn.functional.one_hot(actions, N_ACT).bool())
    with pytest.raises(ValueError, match="BehaviourCloning"):
        reference_update(
            *reference_copy(learner, settings), (obs, actions, rewards, next_obs, terminated), settings
        )


def test_regress_fits_the_targets_and_syncs_the_target_net() -> None:
    """Q_multi initialised from Q_single: the online net fits given Q-values, the target net copies it."""
    torch.manual_seed(38)
    learner = FastLearner(N_IN, N_ACT, settings=eq4(lr=3e-3))
    gen = torch.Generator().manual_seed(39)
    obs = torch.randn(64, N_IN, generator=gen)
    q_targets = torch.tanh(obs[:, :N_ACT]) + 0.5
    before = torch.nn.functional.mse_loss(learner.q_values(obs), q_targets).item()
    after = learner.regress(obs, q_targets, steps=500, batch_size=32, rng=np.random.default_rng(0))
    assert after < before / 20
    assert_nets_close(learner.target, learner.online)
    with pytest.raises(ValueError, match="q_targets"):
        learner.regress(obs, q_targets[:, :5], steps=1, batch_size=4, rng=np.random.default_rng(0))


def test_reference_learner_equals_the_fast_one() -> None:
    """``update: reference`` (autograd, torch.optim.Adam) and ``update: fast``: the same initial weights
    from the same torch seed, the same weights and statistics after the same batches, and a state_dict
    that resumes the reference learner exactly."""
    settings = eq4(gamma=0.97, n_step=5, loss="huber", double_dqn=True, grad_clip=10.0)
    learners = []
    for kind in (FastLearner, ReferenceLearner):
        torch.manual_seed(40)
        learners.append(kind(N_IN, N_ACT, settings=settings))
    fast, reference = learners
    assert_nets_close(fast.online, reference.online)
    gen = torch.Generator().manual_seed(41)
    batches = [(*make_batch(gen), torch.rand(BATCH, generator=gen) < 0.5) for _ in range(6)]
    for step, batch in enumerate(batches[:4]):
        if step == 2:
            fast.sync_target(), reference.sync_target()
        fast.update(*batch), reference.update(*batch)
    fast_stats, reference_stats = fast.pop_stats(), reference.pop_stats()
    for key in UPDATE_STATS:
        assert fast_stats[key] == pytest.approx(reference_stats[key], rel=1e-5, abs=1e-6), key
    assert reference_stats["updates"] == 4
    assert_nets_close(fast.online, reference.online)
    resumed = ReferenceLearner(N_IN, N_ACT, settings=settings)
    resumed.load_state_dict(copy.deepcopy(reference.state_dict()))
    for batch in batches[4:]:
        reference.update(*batch), resumed.update(*batch)
    for a, b in zip(reference.online.parameters(), resumed.online.parameters(), strict=True):
        assert torch.equal(a, b)


def test_fast_update_refuses_a_variant_it_does_not_implement(monkeypatch) -> None:
    """A setting the hand-written update does not know is an error naming it (the reference runs it)."""
    monkeypatch.setattr(FastLearner, "IMPLEMENTS", FastLearner.IMPLEMENTS - {"n_step"})
    settings = eq4(n_step=3)
    with pytest.raises(ValueError, match="does not implement n_step: use update: reference"):
        FastLearner(N_IN, N_ACT, settings=settings)
    FastLearner(N_IN, N_ACT, settings=UpdateSettings())  # at its default the setting changes nothing
    ReferenceLearner(N_IN, N_ACT, settings=settings)


def test_fast_update_equals_reference_over_many_steps() -> None:
    """Float32 agreement does not drift over a longer run (20 steps, target synced every 5)."""
    settings = EQ4
    torch.manual_seed(2)
    learner = FastLearner(N_IN, N_ACT, settings=settings)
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
        learner = FastLearner(N_IN, N_ACT)
        learner.update(obs, actions, rewards, nxt, done)
        results.append(learner.state_dict()["online"])
    assert torch.equal(results[0], results[1])


def test_state_dict_round_trip_continues_bit_identically() -> None:
    settings = eq4(loss="huber", double_dqn=True, grad_clip=1.0)
    gen = torch.Generator().manual_seed(6)
    batches = [make_batch(gen) for _ in range(6)]
    torch.manual_seed(7)
    straight = FastLearner(N_IN, N_ACT, settings=settings)
    torch.manual_seed(7)
    first = FastLearner(N_IN, N_ACT, settings=settings)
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
    resumed = FastLearner(N_IN, N_ACT, settings=settings)
    resumed.load_state_dict(torch.load(buffer, weights_only=True))
    for batch in batches[3:]:
        resumed.update(*batch)
    for key, value in straight.state_dict().items():
        if isinstance(value, torch.Tensor):
            assert torch.equal(value, resumed.state_dict()[key]), key
        else:
            assert value == resumed.state_dict()[key], key


def test_load_state_dict_rejects_other_architecture() -> None:
    sd = FastLearner(N_IN, N_ACT).state_dict()
    with pytest.raises(ValueError, match="arch"):
        FastLearner(N_IN, N_ACT, hidden=(32, 32)).load_state_dict(sd)
    with pytest.raises(ValueError, match="arch"):
        ReferenceLearner(N_IN, N_ACT, dueling=True).load_state_dict(
            ReferenceLearner(N_IN, N_ACT).state_dict()
        )


def hand_built(dueling: bool) -> QNetwork:
    """A network whose Q(s, .) is the same for every s: 1, 3, 2.5, 0, 0, 0 (zero weights, set biases)."""
    net = QNetwork(N_IN, 6, hidden=(4,), dueling=dueling)
    with torch.no_grad():
        for layer in net.linear_blocks():
            layer.weight.zero_()
            layer.bias.zero_()
        advantage = torch.tensor([1.0, 3.0, 2.5, 0.0, 0.0, 0.0])
        if dueling:  # V = 2, A = advantage + 5: Q = V + A - mean A = advantage + 2 - mean(advantage)
            net.value.bias.fill_(2.0)
            net.layers[-1].bias.copy_(advantage + 5.0)
        else:
            net.layers[-1].bias.copy_(advantage)
    return net


@pytest.mark.parametrize("dueling", [False, True])
def test_action_gap_of_a_hand_built_network(dueling: bool) -> None:
    """best - second best of Q(s, .) = 3 - 2.5 = 0.5 on every state; the learner logs the same."""
    net = hand_built(dueling)
    obs = torch.randn(8, N_IN, generator=torch.Generator().manual_seed(20))
    q = net(obs)
    expected = torch.tensor([1.0, 3.0, 2.5, 0.0, 0.0, 0.0]) + (2.0 - 6.5 / 6 if dueling else 0.0)
    torch.testing.assert_close(q, expected.expand(8, 6))
    torch.testing.assert_close(action_gaps(q), torch.full((8,), 0.5))
    learner = learner_class("fast", EQ4, dueling)(N_IN, 6, hidden=(4,), settings=EQ4, dueling=dueling)
    learner.online.load_state_dict(net.state_dict())
    learner.sync_target()
    actions = torch.zeros(8, dtype=torch.int64)
    learner.update(obs, actions, torch.zeros(8), obs, torch.zeros(8, dtype=torch.bool))
    assert learner.pop_stats()["action_gap"] == pytest.approx(0.5, abs=1e-6)  # before the step
    assert action_gaps(torch.tensor([[2.0, 2.0, 1.0]])).item() == 0.0  # a tie has no gap


def test_advantage_learning_target_by_hand() -> None:
    """Bellemare et al. 2016: the target loses alpha (max_b Q^-(s, b) - Q^-(s, a)); terminal rows too."""
    net = hand_built(dueling=False)
    obs = torch.randn(4, N_IN, generator=torch.Generator().manual_seed(21))
    actions = torch.tensor([0, 1, 2, 3])  # gaps to the best (3.0): 2.0, 0.0, 0.5, 3.0
    rewards = torch.tensor([0.5, -1.0, 0.0, 2.0])
    terminated = torch.tensor([False, False, True, True])
    for alpha in (0.0, 0.6):
        settings = eq4(gamma=0.9, advantage_alpha=alpha, loss="mse", lr=1e-3)
        online, target = copy.deepcopy(net), copy.deepcopy(net)
        q_sa = online(obs).gather(1, actions[:, None]).squeeze(1).detach()
        stats = reference_update(online, target, reference_optimizer(online, settings),
                                 (obs, actions, rewards, obs, terminated), settings)  # fmt: skip
        target_by_hand = (
            rewards + 0.9 * torch.tensor([3.0, 3.0, 0.0, 0.0]) - alpha * torch.tensor([2.0, 0.0, 0.5, 3.0])
        )
        assert stats["td_loss"] == pytest.approx(((q_sa - target_by_hand) ** 2).mean().item(), rel=1e-6)


def test_pop_stats_match_hand_computation() -> None:
    torch.manual_seed(9)
    gamma = 0.9
    learner = FastLearner(N_IN, N_ACT, settings=eq4(gamma=gamma))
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
    settings = EQ4
    learner = FastLearner(N_IN, N_ACT, settings=settings)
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
    a = FastLearner(N_IN, N_ACT)
    torch.manual_seed(13)
    b = FastLearner(N_IN, N_ACT)
    assert torch.equal(a.state_dict()["online"], b.state_dict()["online"])  # seeded by the caller
    assert_nets_close(a.target, a.online)  # theta^- = theta at the start (Algorithm 1)
    obs = torch.randn(5, N_IN)
    q = a.q_values(obs)
    assert q.shape == (5, N_ACT) and not q.requires_grad
    assert torch.equal(q, a.online(obs))


def test_update_rejects_bad_shapes() -> None:
    learner = FastLearner(N_IN, N_ACT)
    obs, actions, rewards, next_obs, terminated = make_batch(torch.Generator().manual_seed(14))
    with pytest.raises(ValueError, match="obs"):
        learner.update(obs[:, :5], actions, rewards, next_obs, terminated)
    with pytest.raises(ValueError, match="actions"):
        learner.update(obs, actions[:3], rewards, next_obs, terminated)
    with pytest.raises(ValueError, match="int64"):
        learner.update(obs, actions.int(), rewards, next_obs, terminated)


@pytest.mark.parametrize("hidden", [(), (16,), (32, 16, 8)])
def test_other_architectures_and_batch_sizes(hidden: tuple[int, ...]) -> None:
    settings = eq4(double_dqn=True)
    torch.manual_seed(15)
    learner = FastLearner(N_IN, N_ACT, hidden=hidden, settings=settings)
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


def test_a_learner_refuses_another_kind_of_state_dict() -> None:
    """Learner.load_state_dict checks the architecture, the entries of the learner's kind and G."""
    fast, reference = FastLearner(N_IN, N_ACT), ReferenceLearner(N_IN, N_ACT)
    with pytest.raises(ValueError, match="lacking optimizer"):
        reference.load_state_dict(fast.state_dict())
    with pytest.raises(ValueError, match="lacking exp_avg, exp_avg_sq, step"):
        fast.load_state_dict(reference.state_dict())
    with_bcq = ReferenceLearner(N_IN, N_ACT, settings=UpdateSettings(bcq_threshold=0.3))
    with pytest.raises(ValueError, match="behaviour network"):
        with_bcq.load_state_dict(reference.state_dict())
    with pytest.raises(ValueError, match="n_actions"):
        ReferenceLearner(N_IN, 1)
