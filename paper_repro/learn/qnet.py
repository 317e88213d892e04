"""Q-network and the DQN update of eq. 4 (hyper-parameters of Table 2).

eq. 4:  L(theta) = [ r + gamma * max_a' Q(s', a'; theta^-) - Q(s, a; theta) ]^2

averaged over a minibatch (plain mean of the squared TD error, no 0.5 factor). Optionally (beyond the
paper) the conservative term of CQL(H) (Kumar et al. 2020) is added:
alpha * mean_batch[ logsumexp_a Q(s, a; theta) - Q(s, a_data; theta) ], which keeps the actions the
data never took from drifting above the ones it did. Also beyond the paper, against the vanishing action
gap (``docs``: the collapse of the single-robot runs):

* the advantage-learning operator (Bellemare et al. 2016): the target loses
  alpha_AL * [ max_b Q(s, b; theta^-) - Q(s, a; theta^-) ], which widens the gap between the best
  action and the others by a factor of about 1 / (1 - alpha_AL);
* a dueling head (Wang et al. 2016): the hidden layers end in a value output V(s) and an advantage output
  A(s, .), and Q(s, a) = V(s) + A(s, a) - mean_b A(s, b).

And against the extrapolation error of policy reuse (Algorithm 2), where the memory holds Q_single's
joint action for most states and eq. 4's max runs over 35 joint actions it has never seen
(``docs/findings.md``), on the transitions flagged as demonstrations (Q_single chose the action):

* the CQL(H) term restricted to them (``conservative_data="demonstrations"``);
* DQfD's large-margin loss (Hester et al. 2018):
  lambda * mean_batch[ d * ( max_a [Q(s, a) + l (a != a_E)] - Q(s, a_E) ) ], d = 1 on a demonstration;
* discrete BCQ (Fujimoto et al. 2019): a behaviour-cloning network G(a | s) of the memory's actions
  (:class:`BehaviourCloning`, cross-entropy on every batch) restricts the target's max (the double-DQN
  argmax) to the actions a' with G(a' | s') / max_b G(b | s') > tau, and the policy's argmax likewise
  (:class:`SupportedQNetwork`: what acts and what ``model.pt`` holds).

Two implementations of the same update live here:

* :func:`reference_update` -- the obvious CleanRL-style update (autograd, ``torch.optim.Adam``,
  ``F.mse_loss`` / ``F.huber_loss``, ``clip_grad_norm_``). It is the specification: every variant
  lands here first. :class:`ReferenceLearner` trains with it (``update: reference``).
* :class:`DQNLearner` -- the default update (``update: fast``): the same arithmetic written out by hand
  (forward and backward without autograd) into buffers allocated once, exploiting that dL/dQ(s, .)
  is nonzero only in the action column; all parameters of a network are views into one flat tensor,
  so gradient clipping is two vector ops and Adam is the single fused kernel of
  ``torch.optim.Adam(fused=True)``. It is tested equal to the reference (float32 tolerance).

Speed (CPU, batch 512, 36-64-64-36): about 1.4-1.5x the time of the update's own matrix products
alone, against about 2.5-3x for the reference; see ``paper_repro.bench.learn``. One torch thread is
the robust choice on a small machine (two threads are barely faster and collapse when another
process is busy).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from paper_repro.learn.settings import UpdateSettings

_ALIGN = 16  # floats; each weight/bias block of the flat buffer starts on a 64-byte boundary
_MEAN = 1  # aten loss reduction code for 'mean'
# What one update reports (pop_stats, reference_update): means of the TD loss, Q(s, a), max Q(s, .) of the
# batch, the gradient norm before clipping, and the action gap of the batch states (action_gaps).
UPDATE_STATS = ("td_loss", "q_mean", "q_max", "grad_norm", "action_gap")


class QNetwork(nn.Module):
    """MLP ``obs -> Q(obs, .)``: Linear layers with ReLU in between (default torch init); with
    ``dueling`` the last hidden layer also feeds a value output ``value`` (module docstring)."""

    def __init__(
        self, n_inputs: int, n_actions: int, hidden: tuple[int, ...] = (64, 64), dueling: bool = False
    ) -> None:
        super().__init__()
        sizes = (n_inputs, *hidden, n_actions)
        self.layers = nn.ModuleList(nn.Linear(a, b) for a, b in zip(sizes[:-1], sizes[1:], strict=True))
        self.value = nn.Linear(sizes[-2], 1) if dueling else None

    @property
    def dueling(self) -> bool:
        return self.value is not None

    @property
    def n_inputs(self) -> int:
        return self.layers[0].in_features

    @property
    def n_actions(self) -> int:
        return self.layers[-1].out_features

    def linear_blocks(self) -> list[nn.Linear]:
        """Every Linear layer, input first, the value output (dueling) last."""
        return [*self.layers, *([self.value] if self.value is not None else [])]

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """Return the Q-values, shape ``(B, n_actions)``."""
        h = obs
        for layer in self.layers[:-1]:
            h = F.relu(layer(h))
        q = self.layers[-1](h)
        if self.value is not None:
            q = self.value(h) + q - q.mean(dim=1, keepdim=True)
        return q


def supported_actions(g: nn.Module, obs: torch.Tensor, threshold: float) -> torch.Tensor:
    """``(B, n_actions)`` bool: the actions whose G(a | s) (softmax of ``g``) is above ``threshold`` times
    the likeliest one's (discrete BCQ)."""
    log_g = F.log_softmax(g(obs), dim=1)
    return log_g - log_g.max(dim=1, keepdim=True).values > math.log(threshold)


class SupportedQNetwork(nn.Module):
    """Discrete BCQ's policy network: Q(s, .) of ``q`` where the behaviour-cloning net ``g`` supports the
    action (G(a | s) / max_b G(b | s) > tau), -inf elsewhere, so a greedy policy picks among the actions
    the memory holds."""

    def __init__(self, q: QNetwork, g: QNetwork, threshold: float) -> None:
        super().__init__()
        if not 0.0 < threshold < 1.0:
            raise ValueError(f"threshold must be in (0, 1), got {threshold!r}")
        self.q, self.g, self.threshold = q, g, threshold

    @property
    def n_inputs(self) -> int:
        return self.q.n_inputs

    @property
    def n_actions(self) -> int:
        return self.q.n_actions

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.q(obs).masked_fill(~supported_actions(self.g, obs, self.threshold), -math.inf)


QFunction = QNetwork | SupportedQNetwork  # what acts: Q(s, .), or discrete BCQ's restricted Q


def action_gaps(q: torch.Tensor) -> torch.Tensor:
    """Per row of ``Q(s, .)`` the action gap: best minus second-best value (>= 0)."""
    top2 = torch.topk(q, 2, dim=-1).values
    return top2[..., 0] - top2[..., 1]


# (obs, actions, rewards, next_obs, terminated[, demonstration]): ReplayMemory.sample's tensors
Batch = tuple[torch.Tensor, ...]


class BehaviourCloning:
    """G(a | s) of discrete BCQ: a softmax classifier of the memory's actions (the Q-network's MLP),
    one cross-entropy Adam step per update on that update's batch (autograd in both update paths)."""

    def __init__(
        self, n_inputs: int, n_actions: int, hidden: tuple[int, ...], settings: UpdateSettings,
        device: str | torch.device = "cpu",
    ) -> None:  # fmt: skip
        if not settings.bcq_threshold > 0.0:
            raise ValueError(f"BehaviourCloning needs bcq_threshold > 0, got {settings.bcq_threshold!r}")
        self.net = QNetwork(n_inputs, n_actions, hidden).to(device)
        self.optimizer = reference_optimizer(self.net, settings)
        self.threshold = settings.bcq_threshold

    def restrict(self, q: QNetwork) -> SupportedQNetwork:
        """``q`` restricted to the actions G supports (the policy; it follows both nets' weights)."""
        return SupportedQNetwork(q, self.net, self.threshold)

    @torch.no_grad()
    def allowed(self, obs: torch.Tensor) -> torch.Tensor:
        """``(B, n_actions)`` bool: the actions G supports in each state (:func:`supported_actions`)."""
        return supported_actions(self.net, obs, self.threshold)

    def update(self, obs: torch.Tensor, actions: torch.Tensor) -> None:
        """One cross-entropy step towards the batch's actions."""
        loss = F.cross_entropy(self.net(obs), actions)
        self.optimizer.zero_grad()
        loss.backward()
        self.optimizer.step()

    def state_dict(self) -> dict:
        return {"net": self.net.state_dict(), "optimizer": self.optimizer.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        self.net.load_state_dict(state["net"])
        self.optimizer.load_state_dict(state["optimizer"])


def reference_optimizer(online: nn.Module, settings: UpdateSettings) -> torch.optim.Adam:
    """The ``torch.optim.Adam`` that :func:`reference_update` expects (Table 2: lr 0.001)."""
    return torch.optim.Adam(
        online.parameters(), lr=settings.lr, betas=settings.adam_betas, eps=settings.adam_eps
    )


def reference_update(
    online: nn.Module,
    target: nn.Module,
    optimizer: torch.optim.Optimizer,
    batch: Batch,
    settings: UpdateSettings,
    behaviour: BehaviourCloning | None = None,
) -> dict[str, float]:
    """One plain DQN step of eq. 4 (CleanRL style); returns the same statistics as ``pop_stats``.

    ``batch`` is ``(obs, actions, rewards, next_obs, terminated[, demonstration])``; terminal rows do not
    bootstrap. ``behaviour``: discrete BCQ's G (``settings.bcq_threshold > 0``), stepped after Q.
    """
    if (behaviour is not None) != (settings.bcq_threshold > 0.0):
        raise ValueError("reference_update needs a BehaviourCloning exactly when bcq_threshold > 0")
    obs, actions, rewards, next_obs, terminated, *rest = batch
    demonstration = (rest[0] if rest else torch.zeros_like(terminated)).float()
    with torch.no_grad():
        q_next_target = target(next_obs)
        allowed = None if behaviour is None else behaviour.allowed(next_obs)
        if settings.double_dqn:
            q_next_online = online(next_obs)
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
            q_target = target(obs)
            gap_sa = q_target.max(dim=1).values - q_target.gather(1, actions.unsqueeze(1)).squeeze(1)
            td_target = td_target - settings.advantage_alpha * gap_sa
    q = online(obs)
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
    optimizer.zero_grad()
    (loss + conservative + margin_loss).backward()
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


def _bind_flat(net: QNetwork, flat: torch.Tensor, offsets: list[tuple[int, int]]) -> None:
    """Make the parameters of ``net`` views into ``flat`` (after copying their values in)."""
    for layer, (w_off, b_off) in zip(net.linear_blocks(), offsets, strict=True):
        for name, off in (("weight", w_off), ("bias", b_off)):
            p = getattr(layer, name)
            view = flat[off : off + p.numel()].view_as(p)
            view.copy_(p.detach())
            setattr(layer, name, nn.Parameter(view, requires_grad=False))


class _Learner:
    """What both learners share (:class:`DQNLearner`, :class:`ReferenceLearner`): Q-values without
    gradient and the fit of the online net to given Q-values."""

    n_inputs: int
    n_actions: int
    hidden: tuple[int, ...]
    dueling: bool
    settings: UpdateSettings
    device: torch.device
    online: QNetwork

    def __init__(
        self, n_inputs: int, n_actions: int, hidden: tuple[int, ...], settings: UpdateSettings,
        device: str | torch.device, dueling: bool,
    ) -> None:  # fmt: skip
        self.n_inputs, self.n_actions, self.hidden = n_inputs, n_actions, tuple(hidden)
        self.dueling, self.settings, self.device = dueling, settings, torch.device(device)

    def _new_behaviour(self) -> BehaviourCloning | None:
        """Discrete BCQ's G when ``bcq_threshold > 0`` (made after the online and the target net, in
        both learners: the same initial weights from the same torch seed)."""
        if self.settings.bcq_threshold <= 0.0:
            return None
        return BehaviourCloning(self.n_inputs, self.n_actions, self.hidden, self.settings, self.device)

    def sync_target(self) -> None:
        raise NotImplementedError

    def regress(
        self, obs: torch.Tensor, q_targets: torch.Tensor, steps: int, batch_size: int,
        rng: np.random.Generator,
    ) -> float:  # fmt: skip
        """Fit the online net's Q(obs, .) to ``q_targets`` ``(N, n_actions)``: ``steps`` Adam steps (a fresh
        Adam at the learner's lr) on mean squared errors over every action of ``batch_size`` rows drawn by
        ``rng``; then the target net becomes a copy. The learner's own Adam state stays as it was.
        Returns the mean squared error over all rows at the end."""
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
            self.online.load_state_dict(net.state_dict())  # into the flat parameter buffer
            self.sync_target()
            return F.mse_loss(self.online(obs), q_targets).item()

    @torch.no_grad()
    def q_values(self, obs: torch.Tensor) -> torch.Tensor:
        """Q(obs, .) of the online net, shape ``(B, n_actions)``, without gradient."""
        return self.online(obs)


class DQNLearner(_Learner):
    """Online + target Q-networks, Adam state and the fast hand-written DQN step of eq. 4.

    The update is the arithmetic of :func:`reference_update` without autograd: every intermediate goes
    to a buffer allocated once per batch size; parameters, gradients and Adam moments are flat tensors
    (each layer's weight and bias are views into them, also behind ``online`` / ``target``), so clipping
    and Adam are a few vector ops; the logging statistics accumulate on the device, so :meth:`update`
    never waits for the device. Works on any torch device (CPU tuned).

    ``IMPLEMENTS``: the settings this update knows. A variant added to :func:`reference_update` (and to
    :class:`UpdateSettings`) first is refused here until it is written out too: use ``update: reference``.
    """

    IMPLEMENTS = frozenset(
        {
            "gamma", "lr", "loss", "huber_delta", "double_dqn", "grad_clip", "conservative_alpha",
            "advantage_alpha", "n_step", "conservative_data", "demo_margin_weight", "demo_margin",
            "bcq_threshold", "adam_betas", "adam_eps",
        }
    )  # fmt: skip

    def __init__(
        self,
        n_inputs: int,
        n_actions: int,
        hidden: tuple[int, ...] = (64, 64),
        settings: UpdateSettings = UpdateSettings(),  # noqa: B008 (immutable)
        device: str | torch.device = "cpu",
        dueling: bool = False,
    ) -> None:
        if n_actions < 2:
            raise ValueError(f"n_actions must be >= 2 (the action gap needs two actions), got {n_actions}")
        unknown = [
            f.name
            for f in dataclasses.fields(settings)
            if f.name not in self.IMPLEMENTS and getattr(settings, f.name) != f.default
        ]
        if unknown:
            raise ValueError(
                f"the fast update does not implement {', '.join(unknown)}: use update: reference"
            )
        super().__init__(n_inputs, n_actions, hidden, settings, device, dueling)
        f32 = {"dtype": torch.float32, "device": self.device}

        # Flat layout: [W_0 | b_0 | W_1 | b_1 | ... (| w_V | b_V)], each block 64-byte aligned.
        online = QNetwork(n_inputs, n_actions, self.hidden, dueling)  # on the CPU: same init everywhere
        self._offsets: list[tuple[int, int]] = []
        size = 0
        for layer in online.linear_blocks():
            w_off = size
            b_off = w_off + _round_up(layer.weight.numel())
            size = b_off + _round_up(layer.bias.numel())
            self._offsets.append((w_off, b_off))
        self._theta, self._theta_target, self._grad = (torch.zeros(size, **f32) for _ in range(3))
        self._exp_avg, self._exp_avg_sq = torch.zeros(size, **f32), torch.zeros(size, **f32)
        self._adam_step = torch.zeros((), **f32)  # Adam step count (a tensor, as torch.optim keeps it)
        self.online = online.to(self.device)
        _bind_flat(self.online, self._theta, self._offsets)
        self.target = QNetwork(n_inputs, n_actions, self.hidden, dueling).to(self.device)
        _bind_flat(self.target, self._theta_target, self._offsets)
        self.sync_target()
        self.behaviour = self._new_behaviour()

        # Plain-tensor views used by the update: (W, b) per layer, W^T for the forward, (dW, db); the
        # value output's (dueling) split off from the layers'.
        self._w, self._w_value = self._split(self._views(self._theta))
        self._wt = [(w.t(), b) for w, b in self._w]
        target_w, target_value = self._split(self._views(self._theta_target))
        self._wt_target = [(w.t(), b) for w, b in target_w]
        self._wt_value = None if self._w_value is None else (self._w_value[0].t(), self._w_value[1])
        self._wt_value_target = None if target_value is None else (target_value[0].t(), target_value[1])
        self._dw, self._dw_value = self._split(self._views(self._grad))
        self._one = torch.ones((), **f32)  # dL/dL, fed to the loss backward ops
        # Per-update stats [loss sum, Q(s,a) sum, max Q, grad norm, action gap sum], their running sums.
        self._stat_step = torch.zeros(len(UPDATE_STATS), **f32)
        self._stat = list(self._stat_step)  # 0-dim views, written with out=
        self._stat_sum = torch.zeros(len(UPDATE_STATS), **f32)
        self._n_updates = 0
        self._batch_size = -1

    def _views(self, flat: torch.Tensor) -> list[tuple[torch.Tensor, torch.Tensor]]:
        """(weight (out, in), bias (out,)) views of every Linear block in a flat buffer."""
        out = []
        for layer, (w_off, b_off) in zip(self.online.linear_blocks(), self._offsets, strict=True):
            w = flat[w_off : w_off + layer.weight.numel()].view(layer.weight.shape)
            out.append((w, flat[b_off : b_off + layer.bias.numel()]))
        return out

    def _split(self, views: list) -> tuple[list, tuple | None]:
        """The layers' views and the value output's (None without a dueling head)."""
        return (views[:-1], views[-1]) if self.dueling else (views, None)

    def _alloc(self, b: int) -> None:
        """Allocate the work buffers for batch size ``b`` and the views the update walks through."""
        f32 = {"dtype": torch.float32, "device": self.device}
        s = self.settings
        rows = 2 * b if s.double_dqn else b  # the online net runs on [s; s'] for double DQN
        rows_target = 2 * b if s.advantage_alpha > 0.0 else b  # the target net on [s'; s] for AL
        widths = (*self.hidden, self.n_actions)
        self._x = torch.empty(rows, self.n_inputs, **f32)
        self._x_target = torch.empty(rows_target, self.n_inputs, **f32)
        self._act = [torch.empty(rows, w, **f32) for w in widths]  # online net: post-ReLU, then Q
        self._act_target = [torch.empty(rows_target, w, **f32) for w in widths]
        self._v, self._v_target = torch.empty(rows, 1, **f32), torch.empty(rows_target, 1, **f32)
        self._a_mean, self._a_mean_target = torch.empty(rows, 1, **f32), torch.empty(rows_target, 1, **f32)
        self._best = torch.empty(b, 1, dtype=torch.int64, device=self.device)
        self._q_next, self._not_done, self._y, self._q_sa, self._dq_sa, self._gap_sa, self._demo = (
            torch.empty(b, **f32) for _ in range(7)
        )
        self._covered = torch.empty(b, 1, **f32)  # CQL(H) weight of each row, alpha / b or 0
        self._best_margin = torch.empty(b, 1, dtype=torch.int64, device=self.device)
        # the action gap: best Q(s, .), the best action, Q without it, and its best (the second best)
        self._q_best, self._q_second = torch.empty(b, 1, **f32), torch.empty(b, 1, **f32)
        self._best_s = torch.empty(b, 1, dtype=torch.int64, device=self.device)
        self._q_masked = torch.empty(b, self.n_actions, **f32)
        self._dv = torch.empty(b, 1, **f32)
        # stat sums -> means; with MSE the loss slot holds sum(dq_sa^2) = (4 / b^2) sum(td^2)
        loss_scale = b / 4.0 if s.loss == "mse" else 1.0 / b
        self._stat_scale = torch.tensor([loss_scale, 1.0 / b, 1.0, 1.0, 1.0 / b], **f32)
        self._q = self._act[-1][:b]
        self._q_next_col, self._q_sa_col, self._dq_sa_col, self._gap_sa_col, self._demo_col = (
            t.view(b, 1) for t in (self._q_next, self._q_sa, self._dq_sa, self._gap_sa, self._demo)
        )
        # Backward plan, last layer first: (g, g^T, layer input (None: obs), dW, db, W, dL/d(input)),
        # g being dL/d(pre-activation) of the layer (dL/dQ(s, .) for the last one).
        grads = [torch.empty(b, w, **f32) for w in widths]
        self._backward = []
        for i in range(len(widths) - 1, -1, -1):
            h_in, g_in = (self._act[i - 1][:b], grads[i - 1]) if i > 0 else (None, None)
            self._backward.append((grads[i], grads[i].t(), h_in, *self._dw[i], self._w[i][0], g_in))
        self._batch_size = b

    @staticmethod
    def _forward(weights: list, value: tuple | None, x: torch.Tensor, acts: list, v, a_mean) -> None:
        """MLP forward into the activation buffers (ReLU in place; none after the last layer); with a
        dueling head Q = V + A - mean A in the last buffer (``v``, ``a_mean``: its work buffers)."""
        h = x
        for (w_t, b), out in zip(weights, acts, strict=True):
            torch.addmm(b, h, w_t, out=out)
            if out is acts[-1]:
                break
            out.relu_()
            h = out
        if value is not None:
            torch.addmm(value[1], h, value[0], out=v)
            torch.mean(acts[-1], dim=1, keepdim=True, out=a_mean)
            acts[-1].sub_(a_mean).add_(v)

    def update(
        self,
        obs: torch.Tensor,
        actions: torch.Tensor,
        rewards: torch.Tensor,
        next_obs: torch.Tensor,
        terminated: torch.Tensor,
        demonstration: torch.Tensor | None = None,
    ) -> None:
        """One gradient step of eq. 4 on a batch of tensors on the learner's device.

        obs, next_obs float32 (B, n_inputs); actions int64 (B,); rewards float32 (B,); terminated bool or
        float32 (B,) (nonzero: terminal, no bootstrap); demonstration bool or float32 (B,) (nonzero:
        Q_single chose the action; ``None``: no row). The loss is the batch mean of the squared TD error
        (or of its Huber loss) plus the terms of the settings; same result as :func:`reference_update`.
        """
        b = self._check_batch(obs, actions, rewards, next_obs, terminated, demonstration)
        if b != self._batch_size:
            self._alloc(b)
        if demonstration is None:
            self._demo.zero_()
        else:
            self._demo.copy_(demonstration)
        a = actions.view(b, 1)
        x = self._forward_pass(obs, next_obs)
        y = self._td_target(rewards, next_obs, terminated, a)
        self._loss(y, a)
        sparse = self._loss_gradient(a)
        self._backward_pass(x[:b], actions, sparse)
        self._optimizer_step()
        if self.behaviour is not None:
            self.behaviour.update(obs, actions)

    def _check_batch(
        self, obs: torch.Tensor, actions: torch.Tensor, rewards: torch.Tensor, next_obs: torch.Tensor,
        terminated: torch.Tensor, demonstration: torch.Tensor | None,
    ) -> int:  # fmt: skip
        """The batch size, after checking every shape and the actions' dtype."""
        b = obs.shape[0]
        if obs.shape != (b, self.n_inputs) or next_obs.shape != obs.shape:
            raise ValueError(
                f"obs, next_obs must be ({b}, {self.n_inputs}), got {obs.shape}, {next_obs.shape}"
            )
        if actions.shape != (b,) or rewards.shape != (b,) or terminated.shape != (b,):
            raise ValueError(
                f"actions, rewards, terminated must be ({b},), got {actions.shape}, {rewards.shape}, "
                f"{terminated.shape}"
            )
        if actions.dtype != torch.int64:
            raise ValueError(f"actions must be int64, got {actions.dtype}")
        if demonstration is not None and demonstration.shape != (b,):
            raise ValueError(f"demonstration must be ({b},), got {demonstration.shape}")
        return b

    def _forward_pass(self, obs: torch.Tensor, next_obs: torch.Tensor) -> torch.Tensor:
        """Online net on s (for double DQN on [s; s'], one 2B batch), target net on s' (for advantage
        learning on [s'; s]); returns the online net's input."""
        s = self.settings
        x = torch.cat((obs, next_obs), out=self._x) if s.double_dqn else obs
        self._forward(self._wt, self._wt_value, x, self._act, self._v, self._a_mean)
        x_target = torch.cat((next_obs, obs), out=self._x_target) if s.advantage_alpha > 0.0 else next_obs
        self._forward(
            self._wt_target, self._wt_value_target, x_target, self._act_target, self._v_target,
            self._a_mean_target,
        )  # fmt: skip
        return x

    def _td_target(
        self, rewards: torch.Tensor, next_obs: torch.Tensor, terminated: torch.Tensor, a: torch.Tensor
    ) -> torch.Tensor:
        """y = r + gamma^n (1 - terminated) Q_target(s', a*); a* = argmax of the target / online net
        (BCQ: among the actions G allows); n > 1: the batch holds n-step returns (learn.nstep), n = 1 is
        eq. 4; advantage learning subtracts alpha_AL (max_b Q_target(s, b) - Q_target(s, a))."""
        s, b = self.settings, self._batch_size
        q_target = self._act_target[-1][:b]
        q_next_online = self._act[-1][b:] if s.double_dqn else None
        if self.behaviour is not None:
            banned = self.behaviour.allowed(next_obs).logical_not_()
            if s.double_dqn:
                q_next_online = q_next_online.masked_fill(banned, -math.inf)
            else:
                q_target = q_target.masked_fill(banned, -math.inf)
        if s.double_dqn:
            torch.argmax(q_next_online, dim=1, keepdim=True, out=self._best)
            torch.gather(q_target, 1, self._best, out=self._q_next_col)
        else:
            torch.amax(q_target, dim=1, keepdim=True, out=self._q_next_col)
        torch.logical_not(terminated, out=self._not_done)
        y = torch.addcmul(rewards, self._q_next, self._not_done, value=s.gamma**s.n_step, out=self._y)
        if s.advantage_alpha > 0.0:
            q_target_s = self._act_target[-1][b:]
            torch.amax(q_target_s, dim=1, keepdim=True, out=self._gap_sa_col)
            self._gap_sa_col.sub_(q_target_s.gather(1, a))
            y.sub_(self._gap_sa, alpha=s.advantage_alpha)
        return y

    def _loss(self, y: torch.Tensor, a: torch.Tensor) -> None:
        """dL/dQ(s, a) by the aten loss backward ops (the arithmetic of autograd), the loss itself, and the
        statistics of the step (the action gap: the max of Q with the best action's column, the first
        among ties, set to -inf; twice as fast as topk at 36 actions)."""
        s, q, stat = self.settings, self._q, self._stat
        torch.gather(q, 1, a, out=self._q_sa_col)
        q_sa, dq_sa = self._q_sa, self._dq_sa
        if s.loss == "mse":
            torch.ops.aten.mse_loss_backward.grad_input(self._one, q_sa, y, _MEAN, grad_input=dq_sa)
            torch.dot(dq_sa, dq_sa, out=stat[0])  # dq_sa = 2 td / b
        else:
            torch.ops.aten.huber_loss_backward.out(self._one, q_sa, y, _MEAN, s.huber_delta, grad_input=dq_sa)
            stat[0].copy_(F.huber_loss(q_sa, y, reduction="sum", delta=s.huber_delta))
        torch.sum(q_sa, dim=0, out=stat[1])
        torch.amax(q, out=stat[2])
        torch.amax(q, dim=1, keepdim=True, out=self._q_best)
        torch.argmax(q, dim=1, keepdim=True, out=self._best_s)
        self._q_masked.copy_(q).scatter_(1, self._best_s, -math.inf)
        torch.amax(self._q_masked, dim=1, keepdim=True, out=self._q_second)
        torch.sum(self._q_best.sub_(self._q_second), dim=(0, 1), out=stat[4])

    def _loss_gradient(self, a: torch.Tensor) -> bool:
        """dL/dQ(s, .) into the first backward buffer: dq_sa in column a; the CQL(H) term adds alpha / b
        times softmax(Q(s, .)) - onehot(a) to every row it covers; the large-margin loss lambda / b
        (onehot(a*) - onehot(a)) to each demonstration's, a* = argmax_a [Q(s, a) + l (a != a_E)]; a
        dueling head turns it into dL/dA = dL/dQ - mean_a dL/dQ (and dL/dV = sum_a dL/dQ). Returns
        whether it is nonzero only in column a (the sparse backward)."""
        s, q, b = self.settings, self._q, self._batch_size
        conservative, margin = s.conservative_alpha > 0.0, s.demo_margin_weight > 0.0
        g_q = self._backward[0][0]
        if conservative:
            covered = self._covered
            if s.conservative_data == "demonstrations":
                torch.mul(self._demo_col, s.conservative_alpha / b, out=covered)
            else:
                covered.fill_(s.conservative_alpha / b)
            torch.softmax(q, dim=1, out=g_q).mul_(covered)
            g_q.scatter_add_(1, a, self._dq_sa_col - covered)
        else:
            g_q.zero_().scatter_(1, a, self._dq_sa_col)
        if margin:
            q_margin = self._q_masked  # free again after the action gap
            q_margin.copy_(q).add_(s.demo_margin).scatter_(1, a, self._q_sa_col)
            torch.argmax(q_margin, dim=1, keepdim=True, out=self._best_margin)
            weight = self._demo_col * (s.demo_margin_weight / b)
            g_q.scatter_add_(1, self._best_margin, weight).scatter_add_(1, a, weight.neg_())
        if self.dueling:
            torch.sum(g_q, dim=1, keepdim=True, out=self._dv)
            g_q.sub_(self._dv, alpha=1.0 / self.n_actions)
        return not (conservative or margin or self.dueling)

    def _backward_pass(self, obs: torch.Tensor, actions: torch.Tensor, sparse: bool) -> None:
        """Per layer, last first: dW = g^T h, db = sum g, and the ReLU-masked gradient of the layer input.
        With a sparse dL/dQ the last layer's input gradient dL/dQ @ W is the row W[a] times dq_sa
        (exactly); a dueling head's input gradient gains dL/dV w_V."""
        for i, (g, g_t, h_in, dw, db, w, g_in) in enumerate(self._backward):
            h = obs if h_in is None else h_in
            torch.mm(g_t, h, out=dw)
            torch.sum(g, dim=0, out=db)
            if i == 0 and self.dueling:
                (dw_v, db_v), w_v = self._dw_value, self._w_value[0]
                torch.mm(self._dv.t(), h, out=dw_v)
                torch.sum(self._dv, dim=0, out=db_v)
            if g_in is None:
                break
            if i == 0 and sparse:
                torch.index_select(w, 0, actions, out=g_in).mul_(self._dq_sa_col)
            else:
                torch.mm(g, w, out=g_in)
            if i == 0 and self.dueling:
                g_in.addmm_(self._dv, w_v)
            torch.ops.aten.threshold_backward.grad_input(g_in, h_in, 0.0, grad_input=g_in)

    def _optimizer_step(self) -> None:
        """The global gradient norm (pre-clip, logged) and clip_grad_norm_'s scaling, the statistics into
        their running sums, and Adam on the flat buffers: the one fused kernel of
        ``torch.optim.Adam(fused=True)``."""
        s, grad = self.settings, self._grad
        norm = torch.linalg.vector_norm(grad, out=self._stat[3])
        if s.grad_clip is not None:
            grad.mul_(torch.clamp(s.grad_clip / (norm + 1e-6), max=1.0))
        self._stat_sum.addcmul_(self._stat_step, self._stat_scale)
        self._n_updates += 1
        self._adam_step.add_(1)
        torch._fused_adam_(
            [self._theta], [grad], [self._exp_avg], [self._exp_avg_sq], [], [self._adam_step],
            lr=s.lr, beta1=s.adam_betas[0], beta2=s.adam_betas[1], weight_decay=0.0, eps=s.adam_eps,
            amsgrad=False, maximize=False,
        )  # fmt: skip

    def sync_target(self) -> None:
        """Copy the online weights into the target net (theta^- <- theta)."""
        self._theta_target.copy_(self._theta)

    def pop_stats(self) -> dict[str, float]:
        """Means over the updates since the last call of :data:`UPDATE_STATS`, and ``updates``: their
        number (NaN means when 0). Resets them; the one host sync of the learner."""
        n = self._n_updates
        sums = self._stat_sum.tolist()
        self._stat_sum.zero_()
        self._n_updates = 0
        out = {k: (v / n if n else math.nan) for k, v in zip(UPDATE_STATS, sums, strict=True)}
        out["updates"] = float(n)
        return out

    def state_dict(self) -> dict:
        """Both nets, Adam moments and step count, and the statistics since the last ``pop_stats``, as CPU
        tensors (a resume continues bit-identically)."""
        return {
            "arch": [self.n_inputs, self.n_actions, list(self.hidden), self.dueling],
            "online": self._theta.cpu().clone(),
            "target": self._theta_target.cpu().clone(),
            "exp_avg": self._exp_avg.cpu().clone(),
            "exp_avg_sq": self._exp_avg_sq.cpu().clone(),
            "step": int(self._adam_step.item()),
            "stat_sum": self._stat_sum.cpu().clone(),
            "stat_updates": self._n_updates,
            "behaviour": None if self.behaviour is None else self.behaviour.state_dict(),
        }

    def load_state_dict(self, sd: dict) -> None:
        """Restore what :meth:`state_dict` returned (same architecture required)."""
        arch = [self.n_inputs, self.n_actions, list(self.hidden), self.dueling]
        if [*sd["arch"][:2], list(sd["arch"][2]), *sd["arch"][3:]] != arch:
            raise ValueError(f"state_dict arch {sd['arch']} does not match the learner's {arch}")
        for key, buf in (
            ("online", self._theta),
            ("target", self._theta_target),
            ("exp_avg", self._exp_avg),
            ("exp_avg_sq", self._exp_avg_sq),
        ):
            buf.copy_(sd[key])
        self._adam_step.fill_(int(sd["step"]))
        self._stat_sum.copy_(sd["stat_sum"])  # statistics not yet popped: updates.csv resumes exactly
        self._n_updates = int(sd["stat_updates"])
        if (sd.get("behaviour") is None) != (self.behaviour is None):
            raise ValueError("state_dict and learner disagree on discrete BCQ's behaviour network")
        if self.behaviour is not None:
            self.behaviour.load_state_dict(sd["behaviour"])


class ReferenceLearner(_Learner):
    """The learner of ``update: reference``: online and target :class:`QNetwork`, ``torch.optim.Adam``
    and one :func:`reference_update` (autograd) per step: the specification, for every variant first.
    Same interface, same initial weights for a given torch seed and, to float32 round-off, the same
    results as :class:`DQNLearner` (tested); 2.5-3x slower (``bench learn``)."""

    def __init__(
        self,
        n_inputs: int,
        n_actions: int,
        hidden: tuple[int, ...] = (64, 64),
        settings: UpdateSettings = UpdateSettings(),  # noqa: B008 (immutable)
        device: str | torch.device = "cpu",
        dueling: bool = False,
    ) -> None:
        super().__init__(n_inputs, n_actions, hidden, settings, device, dueling)
        # the construction order of DQNLearner (online, target, behaviour): the same initial weights
        self.online = QNetwork(n_inputs, n_actions, self.hidden, dueling).to(self.device)
        self.target = QNetwork(n_inputs, n_actions, self.hidden, dueling).to(self.device)
        self.sync_target()
        self.behaviour = self._new_behaviour()
        self.optimizer = reference_optimizer(self.online, settings)
        self._stat_sum = dict.fromkeys(UPDATE_STATS, 0.0)
        self._n_updates = 0

    def update(self, *batch: torch.Tensor) -> None:
        """One :func:`reference_update` on (obs, actions, rewards, next_obs, terminated[, demonstration])."""
        stats = reference_update(
            self.online, self.target, self.optimizer, batch, self.settings, self.behaviour
        )
        for key in UPDATE_STATS:
            self._stat_sum[key] += stats[key]
        self._n_updates += 1

    def sync_target(self) -> None:
        self.target.load_state_dict(self.online.state_dict())

    def pop_stats(self) -> dict[str, float]:
        """As :meth:`DQNLearner.pop_stats`."""
        n = self._n_updates
        out = {k: (v / n if n else math.nan) for k, v in self._stat_sum.items()} | {"updates": float(n)}
        self._stat_sum = dict.fromkeys(UPDATE_STATS, 0.0)
        self._n_updates = 0
        return out

    def state_dict(self) -> dict:
        return {
            "arch": [self.n_inputs, self.n_actions, list(self.hidden), self.dueling],
            "online": self.online.state_dict(),
            "target": self.target.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "stat_sum": dict(self._stat_sum),
            "stat_updates": self._n_updates,
            "behaviour": None if self.behaviour is None else self.behaviour.state_dict(),
        }

    def load_state_dict(self, sd: dict) -> None:
        arch = [self.n_inputs, self.n_actions, list(self.hidden), self.dueling]
        if [*sd["arch"][:2], list(sd["arch"][2]), *sd["arch"][3:]] != arch or "optimizer" not in sd:
            raise ValueError(f"state_dict {sd['arch']} is not a reference learner's of arch {arch}")
        self.online.load_state_dict(sd["online"])
        self.target.load_state_dict(sd["target"])
        self.optimizer.load_state_dict(sd["optimizer"])
        self._stat_sum, self._n_updates = dict(sd["stat_sum"]), int(sd["stat_updates"])
        if self.behaviour is not None:
            self.behaviour.load_state_dict(sd["behaviour"])


LEARNERS = {"fast": DQNLearner, "reference": ReferenceLearner}  # the experiment key ``update``


def _round_up(n: int) -> int:
    return -(-n // _ALIGN) * _ALIGN
