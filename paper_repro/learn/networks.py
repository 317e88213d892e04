"""The networks: the Q-network, discrete BCQ's behaviour cloning and the policy it restricts.

* :class:`QNetwork`: an MLP ``obs -> Q(obs, .)`` ("three FC layers", Fig. 3); beyond the paper, a dueling
  head (Wang et al. 2016): the hidden layers end in a value output V(s) and an advantage output A(s, .),
  and Q(s, a) = V(s) + A(s, a) - mean_b A(s, b).
* discrete BCQ (Fujimoto et al. 2019; beyond the paper, against the extrapolation error of policy reuse):
  a behaviour-cloning network G(a | s) of the memory's actions (:class:`BehaviourCloning`, cross-entropy
  on every batch) allows the actions a with G(a | s) / max_b G(b | s) > tau (:func:`supported_actions`);
  the update's target maximises over those only (``learn.reference_update``), and so does the policy
  (:class:`SupportedQNetwork`: what acts and what ``model.pt`` holds).
* :func:`reference_optimizer`: the ``torch.optim.Adam`` of every network trained by autograd (the
  reference update's, G's, the regression of ``Learner.regress``).
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from paper_repro.learn.settings import UpdateSettings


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


def reference_optimizer(online: nn.Module, settings: UpdateSettings) -> torch.optim.Adam:
    """The ``torch.optim.Adam`` that ``reference_update`` expects (Table 2: lr 0.001), also G's and the
    regression's."""
    return torch.optim.Adam(
        online.parameters(), lr=settings.lr, betas=settings.adam_betas, eps=settings.adam_eps
    )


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
