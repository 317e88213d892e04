"""What the two learners of the same DQN update share (the experiment key ``update``).

Two implementations of one gradient step (eq. 4 and the variants beyond the paper, as
``learn.reference_update`` specifies them):

* ``reference`` -- :class:`~paper_repro.learn.reference_update.ReferenceLearner`: the obvious
  CleanRL-style update (autograd, ``torch.optim.Adam``, ``F.mse_loss`` / ``F.huber_loss``,
  ``clip_grad_norm_``). It is the specification: every variant lands there first.
* ``fast`` (the default) -- :class:`~paper_repro.learn.fast_update.FastLearner`: the same arithmetic for
  the terms the workflow's tables train, written out by hand into buffers allocated once (1.2-1.3x faster
  on Q_single's 3 x 256, 2.6-3.1x on the 64-wide Q_multi: ``bench learn``); tested equal to the reference
  (float32 tolerance), and ``learn.fast_factored.FactoredFastLearner`` for an R summed over groups of
  robots. An experiment with another term runs the reference (``learn.updates.learner_class``).

:class:`Learner` is their common part: the one constructor (the subclass builds the online net, the target
net and discrete BCQ's G in that order, so both start from the same weights for a given torch seed),
``pop_stats`` of :data:`UPDATE_STATS`, the architecture record that ``state_dict`` / ``load_state_dict``
check, the Q-values without gradient and the fit of the online net to given Q-values (``regress``), and
a residual Q_multi's frozen prior P (``prior``: the online and target nets are then R, whose output
layer starts at zero, and the policy is P + R), and kickstarting's teacher (``teacher``, its term scaled
by ``kickstart_scale``, which the training loop anneals).
``learn.updates.learner_class`` maps the key to the class.
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np
import torch
import torch.nn.functional as F

from paper_repro.learn.networks import (
    BehaviourCloning,
    FactoredResidual,
    PairPrior,
    QFunction,
    QNetwork,
    ResidualQNetwork,
    reference_optimizer,
    residual_network,
)
from paper_repro.learn.settings import UpdateSettings

# What one update reports (pop_stats, reference_update): means of the TD loss, Q(s, a), max Q(s, .) of the
# batch, the gradient norm before clipping, and the action gap of the batch states (action_gaps).
UPDATE_STATS = ("td_loss", "q_mean", "q_max", "grad_norm", "action_gap")


class Learner:
    """Online and target Q-networks (theta, theta^-), optionally discrete BCQ's G (``behaviour``), and the
    DQN step of the settings (:meth:`update`); a subclass provides the step and its state (module
    docstring)."""

    STATE_KEYS: ClassVar[tuple[str, ...]]
    """The subclass's own entries of :meth:`state_dict` (besides the architecture, the number of updates
    not yet popped and G)."""
    online: QNetwork | FactoredResidual
    target: QNetwork | FactoredResidual
    behaviour: BehaviourCloning | None

    def __init__(
        self,
        n_inputs: int,
        n_actions: int,
        hidden: tuple[int, ...] = (64, 64),
        settings: UpdateSettings = UpdateSettings(),  # noqa: B008 (immutable)
        device: str | torch.device = "cpu",
        dueling: bool = False,
        prior: PairPrior | None = None,
        teacher: PairPrior | None = None,
    ) -> None:
        """``prior``: the frozen P of a residual Q_multi; ``teacher``: kickstarting's pair (kind ``sum``);
        both on the learner's device."""
        if n_actions < 2:
            raise ValueError(f"n_actions must be >= 2 (the action gap needs two actions), got {n_actions}")
        for name, net in (("prior", prior), ("teacher", teacher)):
            if net is not None and (net.n_inputs, net.n_actions) != (n_inputs, n_actions):
                raise ValueError(
                    f"the {name} maps {net.n_inputs} inputs to {net.n_actions} actions, the learner "
                    f"{n_inputs} to {n_actions}"
                )
        if prior is None and settings.residual_l2 > 0.0:
            raise ValueError("residual_l2 needs the prior of a residual Q_multi (residual_prior)")
        if prior is None and settings.residual_over != "team":
            raise ValueError("residual_over needs the prior of a residual Q_multi (residual_prior)")
        if (teacher is None) != (settings.kickstart_weight == 0.0):
            raise ValueError("kickstart_weight > 0 needs a teacher (the Q_single pair), and only then")
        self.n_inputs, self.n_actions, self.hidden = n_inputs, n_actions, tuple(hidden)
        self.dueling, self.settings, self.device = dueling, settings, torch.device(device)
        self.prior, self.teacher = prior, teacher
        self.kickstart_scale = 1.0  # the annealing of the kickstarting term (set before each update)
        self._n_updates = 0  # updates since the last pop_stats
        self._build()
        if prior is not None:  # R starts at zero: Q_multi = P, greedy where the pair is
            with torch.no_grad():
                for layer in self.online.linear_blocks()[-2 if dueling else -1 :]:
                    layer.weight.zero_(), layer.bias.zero_()
            self.sync_target()

    def _build(self) -> None:
        """Make the networks (online, target, then :meth:`_new_behaviour`), the optimizer state and the
        statistics' sums."""
        raise NotImplementedError

    def _new_network(self) -> QNetwork | FactoredResidual:
        """An online or target network: over the inputs and actions, or a residual Q_multi's R over the
        groups of robots of ``residual_over`` (``networks.residual_network``)."""
        robots = 1 if self.prior is None else self.prior.num_robots
        return residual_network(
            self.n_inputs, self.n_actions, self.hidden, self.dueling, self.settings.residual_over, robots
        ).to(self.device)

    def _new_behaviour(self) -> BehaviourCloning | None:
        """Discrete BCQ's G when ``bcq_threshold > 0`` (made after the online and the target net, in
        both learners: the same initial weights from the same torch seed)."""
        if self.settings.bcq_threshold <= 0.0:
            return None
        return BehaviourCloning(self.n_inputs, self.n_actions, self.hidden, self.settings, self.device)

    def update(self, *batch: torch.Tensor) -> None:
        """One gradient step on (obs, actions, rewards, next_obs, terminated[, demonstration[,
        robot_values, next_robot_values]]) (``ReplayMemory.sample``; the robots' Q_single values are
        needed with a prior or a teacher)."""
        raise NotImplementedError

    def sync_target(self) -> None:
        """Copy the online weights into the target net (theta^- <- theta)."""
        raise NotImplementedError

    def _pop_stat_sums(self) -> list[float]:
        """The sums of :data:`UPDATE_STATS` over the updates since the last call, in that order; resets
        them."""
        raise NotImplementedError

    def pop_stats(self) -> dict[str, float]:
        """Means over the updates since the last call of :data:`UPDATE_STATS`, and ``updates``: their
        number (NaN means when 0). Resets them; the one host sync of the fast learner."""
        n = self._n_updates
        sums = self._pop_stat_sums()
        self._n_updates = 0
        out = {k: (v / n if n else math.nan) for k, v in zip(UPDATE_STATS, sums, strict=True)}
        out["updates"] = float(n)
        return out

    def _arch(self) -> list:
        over = self.settings.residual_over  # a factored R's groups (absent for the team's, as before them)
        factored = [over] if over != "team" else []
        return [self.n_inputs, self.n_actions, list(self.hidden), self.dueling, *factored]

    def _own_state(self) -> dict:
        """The subclass's entries of :meth:`state_dict` (:attr:`STATE_KEYS`, the statistics' sums last)."""
        raise NotImplementedError

    def _load_own(self, sd: dict) -> None:
        """Restore the entries of :attr:`STATE_KEYS`."""
        raise NotImplementedError

    def state_dict(self) -> dict:
        """The architecture, the networks, the optimizer state, the statistics since the last
        ``pop_stats`` and G's state: tensors and plain data (a resume continues bit-identically)."""
        return {
            "arch": self._arch(),
            **self._own_state(),
            "stat_updates": self._n_updates,
            "behaviour": None if self.behaviour is None else self.behaviour.state_dict(),
        }

    def load_state_dict(self, sd: dict) -> None:
        """Restore what :meth:`state_dict` returned (the same architecture and kind of learner required)."""
        arch = self._arch()
        lacking = [key for key in self.STATE_KEYS if key not in sd]
        if [*sd["arch"][:2], list(sd["arch"][2]), *sd["arch"][3:]] != arch or lacking:
            lacks = f", lacking {', '.join(lacking)}" if lacking else ""
            raise ValueError(
                f"state_dict (arch {sd['arch']}{lacks}) is not a {type(self).__name__}'s of arch {arch}"
            )
        if (sd.get("behaviour") is None) != (self.behaviour is None):
            raise ValueError("state_dict and learner disagree on discrete BCQ's behaviour network")
        self._load_own(sd)
        self._n_updates = int(sd["stat_updates"])  # statistics not yet popped: updates.csv resumes exactly
        if self.behaviour is not None:
            self.behaviour.load_state_dict(sd["behaviour"])

    def regress(
        self, obs: torch.Tensor, q_targets: torch.Tensor, steps: int, batch_size: int,
        rng: np.random.Generator,
    ) -> float:  # fmt: skip
        """Fit the online net's Q(obs, .) to ``q_targets`` ``(N, n_actions)``: ``steps`` Adam steps (a fresh
        Adam at the learner's lr) on mean squared errors over every action of ``batch_size`` rows drawn by
        ``rng``; then the target net becomes a copy. The learner's own Adam state stays as it was.
        Returns the mean squared error over all rows at the end."""
        if self.prior is not None:
            raise ValueError("regress fits a whole Q_multi; a residual one starts at its prior already")
        if q_targets.shape != (obs.shape[0], self.n_actions) or obs.shape[1:] != (self.n_inputs,):
            raise ValueError(
                f"obs, q_targets must be (N, {self.n_inputs}), (N, {self.n_actions}), got {obs.shape}, "
                f"{q_targets.shape}"
            )
        net = QNetwork(self.n_inputs, self.n_actions, self.hidden, self.dueling).to(self.device)
        net.load_state_dict(self.online.state_dict())
        optimizer = reference_optimizer(net, self.settings)
        for _ in range(steps):
            rows = torch.from_numpy(rng.integers(0, len(obs), batch_size)).to(self.device)
            loss = F.mse_loss(net(obs[rows]), q_targets[rows])
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
        with torch.no_grad():
            self.online.load_state_dict(net.state_dict())  # the fast learner: into its flat buffer
            self.sync_target()
            return F.mse_loss(self.online(obs), q_targets).item()

    def policy_network(self) -> QFunction:
        """What acts and what ``model.pt`` holds: the online net, or P + R (residual), restricted by G to
        the actions it supports (discrete BCQ); it follows the online weights."""
        q = self.online if self.prior is None else ResidualQNetwork(self.online, self.prior)
        return q if self.behaviour is None else self.behaviour.restrict(q)

    @torch.no_grad()
    def q_values(self, obs: torch.Tensor) -> torch.Tensor:
        """Q(obs, .) of the online net (P + R for a residual Q_multi), shape ``(B, n_actions)``, without
        gradient."""
        return self.online(obs) if self.prior is None else self.prior(obs) + self.online(obs)
