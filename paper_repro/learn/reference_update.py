"""The DQN update of eq. 4 (hyper-parameters of Table 2), written the obvious way: the specification.

eq. 4:  L(theta) = [ r + gamma * max_a' Q(s', a'; theta^-) - Q(s, a; theta) ]^2

averaged over a minibatch (plain mean of the squared TD error, no 0.5 factor). Optionally (beyond the
paper) the conservative term of CQL(H) (Kumar et al. 2020) is added:
alpha * mean_batch[ logsumexp_a Q(s, a; theta) - Q(s, a_data; theta) ], which keeps the actions the
data never took from drifting above the ones it did. Also beyond the paper, against the vanishing action
gap (``docs``: the collapse of the single-robot runs):

* the advantage-learning operator (Bellemare et al. 2016): the target loses
  alpha_AL * [ max_b Q(s, b; theta^-) - Q(s, a; theta^-) ], which widens the gap between the best
  action and the others by a factor of about 1 / (1 - alpha_AL);
* a dueling head (``learn.networks.QNetwork``, Wang et al. 2016).

And against the extrapolation error of policy reuse (Algorithm 2), where the memory holds Q_single's
joint action for most states and eq. 4's max runs over 35 joint actions it has never seen
(``docs/policy_reuse.md``), on the transitions flagged as demonstrations (Q_single chose the action):

* the CQL(H) term restricted to them (``conservative_data="demonstrations"``);
* DQfD's large-margin loss (Hester et al. 2018):
  lambda * mean_batch[ d * ( max_a [Q(s, a) + l (a != a_E)] - Q(s, a_E) ) ], d = 1 on a demonstration;
* discrete BCQ (Fujimoto et al. 2019): the behaviour-cloning network G(a | s) of the memory's actions
  (``learn.networks.BehaviourCloning``) restricts the target's max (the double-DQN argmax) to the actions
  a' with G(a' | s') / max_b G(b | s') > tau.

And a residual Q_multi (``learn.networks.ResidualQNetwork``): with a ``prior`` P, every Q above is
P(s, .) + R(s, .), the online and target networks being R's, and the loss gains
lambda_R * mean_batch,a R(s, a; theta)^2 (``residual_l2``), which pulls R towards zero (with
``residual_l2_centred``: R(s, a) - mean_b R(s, b), so that only R's reordering of the actions is pulled,
not its state value); where R is a sum over groups of robots (``learn.networks.FactoredResidual``), the
term is lambda_R * mean_batch sum_g mean_a R_g(s, a)^2 over each group's own table (centred on its own
mean). And
kickstarting (Schmitt et al. 2018): with a ``teacher`` T (the pair's Q_single(s1, a1) + Q_single(s2, a2),
``learn.networks.PairPrior`` of kind ``sum``), the loss gains
lambda_K * scale * mean_batch KL(softmax(T(s, .) / tau) || softmax(Q(s, .) / tau)), the product of the two
robots' softmaxes being the softmax of the sum; ``scale`` anneals it (psi).

:func:`reference_update` is the obvious CleanRL-style update (autograd, ``torch.optim.Adam``,
``F.mse_loss`` / ``F.huber_loss``, ``clip_grad_norm_``): the one place where each term is written.
:class:`ReferenceLearner` trains with it (``update: reference``, and ``update: fast`` for an experiment
with a term the fast update does not implement); ``learn.fast_update.FastLearner`` is the arithmetic of
the workflow's tables' terms written out by hand (``update: fast``, tested equal).
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from paper_repro.learn.learner import UPDATE_STATS, Learner
from paper_repro.learn.networks import BehaviourCloning, FactoredResidual, action_gaps, reference_optimizer
from paper_repro.learn.settings import UpdateSettings

# (obs, actions, rewards, next_obs, terminated[, demonstration]): ReplayMemory.sample's tensors
Batch = tuple[torch.Tensor, ...]


def reference_update(
    online: nn.Module,
    target: nn.Module,
    optimizer: torch.optim.Optimizer,
    batch: Batch,
    settings: UpdateSettings,
    behaviour: BehaviourCloning | None = None,
    prior: nn.Module | None = None,
    teacher: nn.Module | None = None,
    kickstart_scale: float = 1.0,
) -> dict[str, float]:
    """One plain DQN step of eq. 4 (CleanRL style); returns the same statistics as ``pop_stats``.

    ``batch`` is ``(obs, actions, rewards, next_obs, terminated[, demonstration[, robot_values,
    next_robot_values]])``; terminal rows do not bootstrap. ``behaviour``: discrete BCQ's G
    (``settings.bcq_threshold > 0``), stepped after Q. ``prior``: the frozen P of a residual Q_multi
    (``online`` and ``target`` are then R's); ``teacher``: kickstarting's T (``settings.kickstart_weight >
    0``), its term weighted by ``kickstart_scale`` too; both combine the batch's Q_single values of each
    robot for s and s' (``PairPrior.robot_values``).
    """
    obs, actions, rewards, next_obs, terminated, *rest = batch
    _check_inputs(settings, behaviour, prior, teacher, len(rest) >= 3)
    demonstration = (rest[0] if rest else torch.zeros_like(terminated)).float()
    p, p_next = (0.0, 0.0) if prior is None else (prior.combine(rest[1]), prior.combine(rest[2]))
    with torch.no_grad():
        q_next_target = target(next_obs) + p_next
        allowed = None if behaviour is None else behaviour.allowed(next_obs)
        if settings.double_dqn:
            q_next_online = online(next_obs) + p_next
            if allowed is not None:
                q_next_online = q_next_online.masked_fill(~allowed, -math.inf)
            best = q_next_online.argmax(dim=1, keepdim=True)
            q_next = q_next_target.gather(1, best).squeeze(1)
        else:
            if allowed is not None:
                q_next_target = q_next_target.masked_fill(~allowed, -math.inf)
            q_next = q_next_target.max(dim=1).values
        td_target = rewards + settings.gamma**settings.n_step * (1.0 - terminated.float()) * q_next
        if settings.advantage_alpha > 0.0:
            q_target = target(obs) + p
            gap_sa = q_target.max(dim=1).values - q_target.gather(1, actions.unsqueeze(1)).squeeze(1)
            td_target = td_target - settings.advantage_alpha * gap_sa
    if isinstance(online, FactoredResidual):  # R the sum of the groups' terms, each pulled on its own
        terms = online.terms(obs)
        residual = online.combine(terms)
        terms = terms.view(len(obs), len(online.groups), -1)
    else:
        residual = online(obs)
        terms = residual[:, None]  # the team's one term
    q = residual + p
    q_sa = q.gather(1, actions.unsqueeze(1)).squeeze(1)
    if settings.loss == "mse":
        loss = F.mse_loss(q_sa, td_target)
    else:
        loss = F.huber_loss(q_sa, td_target, delta=settings.huber_delta)
    covered = demonstration if settings.conservative_data == "demonstrations" else torch.ones_like(q_sa)
    conservative = settings.conservative_alpha * (covered * (torch.logsumexp(q, dim=1) - q_sa)).mean()
    margins = settings.demo_margin * (1.0 - F.one_hot(actions, q.shape[1]).float())
    above_demonstration = (q + margins).max(dim=1).values - q_sa
    margin_loss = settings.demo_margin_weight * (demonstration * above_demonstration).mean()
    pulled = terms - terms.mean(dim=2, keepdim=True) if settings.residual_l2_centred else terms
    pull_to_zero = settings.residual_l2 * pulled.square().mean(dim=(0, 2)).sum()
    kickstart = 0.0 if teacher is None else _kickstart_term(q, teacher.combine(rest[1]), settings)
    optimizer.zero_grad()
    (loss + conservative + margin_loss + pull_to_zero + kickstart_scale * kickstart).backward()
    max_norm = settings.grad_clip if settings.grad_clip is not None else math.inf
    grad_norm = torch.nn.utils.clip_grad_norm_(online.parameters(), max_norm)  # returns the pre-clip norm
    optimizer.step()
    if behaviour is not None:
        behaviour.update(obs, actions)
    return {
        "td_loss": loss.item(),
        "q_mean": q_sa.mean().item(),
        "q_max": q.max().item(),
        "grad_norm": grad_norm.item(),
        "action_gap": action_gaps(q.detach()).mean().item(),
    }


def _check_inputs(
    settings: UpdateSettings, behaviour: BehaviourCloning | None, prior: nn.Module | None,
    teacher: nn.Module | None, has_robot_values: bool,
) -> None:  # fmt: skip
    """The networks :func:`reference_update` needs for ``settings``, and the batch's robot values for a
    prior or a teacher."""
    if (behaviour is not None) != (settings.bcq_threshold > 0.0):
        raise ValueError("reference_update needs a BehaviourCloning exactly when bcq_threshold > 0")
    if prior is None and settings.residual_l2 > 0.0:
        raise ValueError("reference_update: residual_l2 needs the prior of a residual Q_multi")
    if (teacher is not None) != (settings.kickstart_weight > 0.0):
        raise ValueError("reference_update needs a teacher exactly when kickstart_weight > 0")
    if (prior is not None or teacher is not None) and not has_robot_values:
        raise ValueError("reference_update: a prior or a teacher needs the batch's robot_values")


def _kickstart_term(q: torch.Tensor, teacher_logits: torch.Tensor, settings: UpdateSettings) -> torch.Tensor:
    """lambda_K * mean_batch KL(softmax(T / tau) || softmax(Q / tau)) (before the annealing's scale)."""
    tau = settings.kickstart_temperature
    pair = F.softmax(teacher_logits / tau, dim=1)
    divergence = F.kl_div(F.log_softmax(q / tau, dim=1), pair, reduction="batchmean")
    return settings.kickstart_weight * divergence


class ReferenceLearner(Learner):
    """The learner of ``update: reference``: online and target networks (``Learner._new_network``),
    ``torch.optim.Adam`` and one :func:`reference_update` (autograd) per step: the specification, for
    every variant first.
    Same interface, same initial weights for a given torch seed and, to float32 round-off, the same
    results as ``FastLearner`` where that implements the terms (tested); 1.2-1.3x slower on Q_single's
    3 x 256, 2.6-3.1x on the 64-wide Q_multi (``bench learn``), and the only update of the screens'
    terms."""

    STATE_KEYS = ("online", "target", "optimizer", "stat_sum")

    def _build(self) -> None:
        # the construction order of FastLearner (online, target, behaviour): the same initial weights
        self.online, self.target = self._new_network(), self._new_network()
        self.sync_target()
        self.behaviour = self._new_behaviour()
        self.optimizer = reference_optimizer(self.online, self.settings)
        self._stat_sum = dict.fromkeys(UPDATE_STATS, 0.0)

    def update(self, *batch: torch.Tensor) -> None:
        """One :func:`reference_update` on (obs, actions, rewards, next_obs, terminated[, demonstration[,
        robot_values, next_robot_values]])."""
        stats = reference_update(
            self.online, self.target, self.optimizer, batch, self.settings, self.behaviour, self.prior,
            self.teacher, self.kickstart_scale,
        )  # fmt: skip
        for key in UPDATE_STATS:
            self._stat_sum[key] += stats[key]
        self._n_updates += 1

    def sync_target(self) -> None:
        self.target.load_state_dict(self.online.state_dict())

    def _pop_stat_sums(self) -> list[float]:
        sums = [self._stat_sum[key] for key in UPDATE_STATS]
        self._stat_sum = dict.fromkeys(UPDATE_STATS, 0.0)
        return sums

    def _own_state(self) -> dict:
        return {
            "online": self.online.state_dict(),
            "target": self.target.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "stat_sum": dict(self._stat_sum),
        }

    def _load_own(self, sd: dict) -> None:
        self.online.load_state_dict(sd["online"])
        self.target.load_state_dict(sd["target"])
        self.optimizer.load_state_dict(sd["optimizer"])
        self._stat_sum = dict(sd["stat_sum"])
