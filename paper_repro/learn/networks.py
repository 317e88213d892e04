"""The networks: the Q-network, discrete BCQ's behaviour cloning and the policy it restricts.

* :class:`QNetwork`: an MLP ``obs -> Q(obs, .)`` ("three FC layers", Fig. 3); beyond the paper, a dueling
  head (Wang et al. 2016): the hidden layers end in a value output V(s) and an advantage output A(s, .),
  and Q(s, a) = V(s) + A(s, a) - mean_b A(s, b).
* discrete BCQ (Fujimoto et al. 2019; beyond the paper, against the extrapolation error of policy reuse):
  a behaviour-cloning network G(a | s) of the memory's actions (:class:`BehaviourCloning`, cross-entropy
  on every batch) allows the actions a with G(a | s) / max_b G(b | s) > tau (:func:`supported_actions`);
  the update's target maximises over those only (``learn.reference_update``), and so does the policy
  (:class:`SupportedQNetwork`: what acts and what ``model.pt`` holds).
* a residual Q_multi (beyond the paper, against the same extrapolation error; Silver et al. 2018,
  Residual Policy Learning; Li et al. 2023, Residual Q-Learning): Q_multi(S, a1, a2) = P(S, a1, a2) +
  R(S, a1, a2), P the frozen Q_single on each robot's own frames (:class:`PairPrior`), R the learnt
  Q-network, its output layer starting at zero (:class:`ResidualQNetwork`: what acts and what
  ``model.pt`` holds), so that the greedy joint action at the start is the pair's. For more robots,
  R may be a sum of terms over groups of robots, one network shared by every group
  (:class:`FactoredResidual`): over pairs, a coordination graph; over single robots, VDN's sum.
* :func:`reference_optimizer`: the ``torch.optim.Adam`` of every network trained by autograd (the
  reference update's, G's, the regression of ``Learner.regress``).
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import torch
import torch.nn.functional as F
from torch import nn

from paper_repro.learn.settings import RESIDUAL_TERMS, UpdateSettings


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

    def __init__(self, q: QNetwork | ResidualQNetwork, g: QNetwork, threshold: float) -> None:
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


PRIORS = ("sum", "mean", "mean_advantages", "advantages")  # P's scale (residual_prior, but for none)


class PairPrior(nn.Module):
    """P(S, .) of a residual Q_multi over the joint action index a1 * 6 + a2 (Fig. 3): the frozen Q_single
    on each robot's own latest frames of the joint stack S, Q_k = Q_single(s_k, .), combined by ``kind``:

    * ``sum``: Q_1(a1) + Q_2(a2). Each Q_single estimates a whole one-robot return, so the success reward
      is counted once per robot;
    * ``mean``: (Q_1(a1) + Q_2(a2)) / 2: one return, but each robot's action gaps halved;
    * ``mean_advantages``: mean_k V_k + A_1(a1) + A_2(a2), V_k = max_a Q_k(a) and A_k = Q_k - V_k: the
      mean's value and each robot's own gaps;
    * ``advantages``: A_1(a1) + A_2(a2): each robot's own gaps and no value, which R learns from zero (a
      learnt value plus the robots' advantages; on the pair's own episodes its value is near zero:
      docs/residual_q_multi.md).

    Every kind is greedy where the pair is (argmax_a1 Q_1, argmax_a2 Q_2). No parameter trains.
    ``single_frame_size``: the numbers of each frame Q_single reads, the first of each (its state's parts:
    ``rules.reads_prefix``; ``None``: the whole frame), where R reads every frame whole."""

    def __init__(
        self,
        q_single: QNetwork,
        num_robots: int,
        frames: int,
        frame_size: int,
        kind: str,
        single_frame_size: int | None = None,
    ) -> None:
        super().__init__()
        if kind not in PRIORS:
            raise ValueError(f"the prior's kind must be one of {PRIORS}, got {kind!r}")
        single_frame_size = frame_size if single_frame_size is None else single_frame_size
        single_frames, rest = divmod(q_single.n_inputs, single_frame_size)
        if rest or not 0 < single_frames <= frames or single_frame_size > frame_size:
            raise ValueError(
                f"Q_single reads {q_single.n_inputs} inputs: not 1 to {frames} frames of the first "
                f"{single_frame_size} of {frame_size} numbers"
            )
        self.q_single = q_single.requires_grad_(False)
        self.num_robots, self.frames, self.frame_size, self.kind = num_robots, frames, frame_size, kind
        self.single_frames, self.single_frame_size = single_frames, single_frame_size

    @property
    def n_inputs(self) -> int:
        return self.num_robots * self.frames * self.frame_size

    @property
    def n_actions(self) -> int:
        return self.q_single.n_actions**self.num_robots

    def arch(self) -> dict[str, Any]:
        """What rebuilds the prior from a ``model.pt`` (:meth:`from_arch`; the weights are its state_dict)."""
        q = self.q_single
        hidden = [layer.out_features for layer in q.layers[:-1]]
        return {
            "kind": self.kind, "num_robots": self.num_robots, "frames": self.frames,
            "frame_size": self.frame_size, "q_single": [q.n_inputs, q.n_actions, hidden, q.dueling],
            "single_frame_size": self.single_frame_size,
        }  # fmt: skip

    @classmethod
    def from_arch(cls, arch: dict[str, Any]) -> PairPrior:
        """A prior of the architecture :meth:`arch` returned, its Q_single's weights to be loaded."""
        n_inputs, n_actions, hidden, dueling = arch["q_single"]
        q_single = QNetwork(n_inputs, n_actions, tuple(hidden), dueling)
        return cls(
            q_single, arch["num_robots"], arch["frames"], arch["frame_size"], arch["kind"],
            arch.get("single_frame_size"),  # absent from a model stored before frames grew beyond Q_single's
        )  # fmt: skip

    @property
    def robot_values_size(self) -> int:
        """Numbers of :meth:`robot_values` per state: Q_single(s_k, .) of every robot."""
        return self.num_robots * self.q_single.n_actions

    @torch.no_grad()
    def robot_values(self, obs: torch.Tensor) -> torch.Tensor:
        """Q_k = Q_single(s_k, .) of each robot on its own latest frames of ``obs``, ``(B, R * 6)`` (robot
        1's first): what the replay memory keeps beside each state, so that an update combines them
        (:meth:`combine`) instead of running Q_single on every sampled state."""
        b = obs.shape[0]
        own = obs.view(b, self.num_robots, self.frames, self.frame_size)[
            :, :, -self.single_frames :, : self.single_frame_size
        ]
        flat = own.reshape(b * self.num_robots, self.single_frames * self.single_frame_size)
        return self.q_single(flat).view(b, self.robot_values_size)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """P(S, .), shape ``(B, n_actions)``, column a1 * 6 + a2 (``policy.encode_joint_actions``)."""
        return self.combine(self.robot_values(obs))

    @torch.no_grad()
    def combine(self, robot_values: torch.Tensor) -> torch.Tensor:
        """P(S, .) from the robots' Q_single values ``(B, R * 6)`` of :meth:`robot_values`."""
        b = robot_values.shape[0]
        q = robot_values.view(b, self.num_robots, self.q_single.n_actions)
        offset = torch.zeros(b, 1, dtype=q.dtype, device=q.device)
        if self.kind in ("mean_advantages", "advantages"):
            values = q.max(dim=2, keepdim=True).values
            q = q - values  # each robot's advantages
            if self.kind == "mean_advantages":
                offset = values.mean(dim=1)  # and the robots' mean value
        joint = q[:, 0]
        for k in range(1, self.num_robots):  # the outer sum, the first robot's action most significant
            joint = (joint[:, :, None] + q[:, k][:, None, :]).flatten(1)
        if self.kind == "mean":
            joint = joint / self.num_robots
        return joint + offset


class ResidualQNetwork(nn.Module):
    """A residual Q_multi: Q(S, .) = P(S, .) + R(S, .), ``prior`` P frozen (:class:`PairPrior`),
    ``residual`` R the Q-network that trains (module docstring)."""

    def __init__(self, residual: QNetwork | FactoredResidual, prior: PairPrior) -> None:
        super().__init__()
        if (residual.n_inputs, residual.n_actions) != (prior.n_inputs, prior.n_actions):
            raise ValueError(
                f"R maps {residual.n_inputs} inputs to {residual.n_actions} actions, P {prior.n_inputs} to "
                f"{prior.n_actions}"
            )
        self.residual, self.prior = residual, prior

    @property
    def n_inputs(self) -> int:
        return self.residual.n_inputs

    @property
    def n_actions(self) -> int:
        return self.residual.n_actions

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.prior(obs) + self.residual(obs)


class FactoredResidual(nn.Module):
    """R of a residual Q_multi as a sum of terms over groups of robots, one network ``net`` shared by every
    group (beyond the paper): over pairs (``group_size`` 2), R(S, a_1..a_N) = sum_{i<j} R(s_i, s_j, a_i,
    a_j), a coordination graph (Boehmer, Kurin and Whiteson 2020, Deep Coordination Graphs); over robots
    (1), sum_i R(s_i, a_i), the sum of VDN (Sunehag et al. 2018). A group's input is its robots' frames in
    the order of their index, its output column a_i * 6 + a_j, so that each pair is one term, seen once;
    with two robots the one pair's input is the whole stack and R is the team's network. The joint table
    over the 6^N joint actions is each group's table broadcast over the other robots' actions and summed
    (:meth:`combine`): the greedy joint action exactly, by its argmax. The L2 terms pull each group's own
    table (``learn.reference_update``): with two robots, the team's pull."""

    def __init__(self, net: QNetwork, num_robots: int, group_size: int) -> None:
        super().__init__()
        robot_inputs, rest = divmod(net.n_inputs, group_size)
        actions = round(net.n_actions ** (1 / group_size))
        if rest or actions**group_size != net.n_actions or not 1 <= group_size <= num_robots:
            raise ValueError(
                f"a network of {net.n_inputs} inputs and {net.n_actions} actions is not one over groups of "
                f"{group_size} of {num_robots} robots"
            )
        self.net, self.num_robots, self.group_size = net, num_robots, group_size
        self.robot_inputs, self.robot_actions = robot_inputs, actions
        self.groups = list(itertools.combinations(range(num_robots), group_size))
        members = torch.tensor([k for group in self.groups for k in group], dtype=torch.int64)
        self.register_buffer("members", members, persistent=False)
        # each group's table as a view broadcast over the joint table's axes (batch first)
        self.broadcast_shapes = [
            [-1, *(actions if k in group else 1 for k in range(num_robots))] for group in self.groups
        ]

    @property
    def n_inputs(self) -> int:
        return self.num_robots * self.robot_inputs

    @property
    def n_actions(self) -> int:
        return self.robot_actions**self.num_robots

    @property
    def dueling(self) -> bool:
        return self.net.dueling

    def linear_blocks(self) -> list[nn.Linear]:
        """The shared network's Linear layers (:meth:`QNetwork.linear_blocks`)."""
        return self.net.linear_blocks()

    def group_inputs(self, obs: torch.Tensor, out: torch.Tensor | None = None) -> torch.Tensor:
        """``(B * G, group_size * robot_inputs)``: the frames of each group's robots, row b * G + g."""
        b = obs.shape[0]
        frames = obs.view(b, self.num_robots, self.robot_inputs)
        if out is None:
            return frames.index_select(1, self.members).reshape(b * len(self.groups), -1)
        torch.index_select(frames, 1, self.members, out=out.view(b, -1, self.robot_inputs))
        return out

    def combine(self, group_q: torch.Tensor, out: torch.Tensor | None = None) -> torch.Tensor:
        """The joint table ``(B, 6^N)`` (column ``policy.encode_joint_actions``) from the groups' tables
        ``(B * G, 6^group_size)``: each broadcast over the other robots' actions, summed in group order."""
        b = group_q.shape[0] // len(self.groups)
        per_group = group_q.view(b, len(self.groups), -1)
        if out is None:
            out = torch.empty(b, self.n_actions, dtype=group_q.dtype, device=group_q.device)
        joint = out.view(b, *(self.robot_actions,) * self.num_robots)
        for k, shape in enumerate(self.broadcast_shapes):
            term = per_group[:, k].reshape(shape)
            if k == 0:
                joint.copy_(term)
            else:
                joint.add_(term)
        return out

    def terms(self, obs: torch.Tensor) -> torch.Tensor:
        """Each group's table ``(B * G, 6^group_size)``, row b * G + g: the shared network on its frames."""
        return self.net(self.group_inputs(obs))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """R(S, .), shape ``(B, 6^N)``."""
        return self.combine(self.terms(obs))


def residual_network(
    n_inputs: int, n_actions: int, hidden: tuple[int, ...], dueling: bool, residual_over: str,
    num_robots: int,
) -> QNetwork | FactoredResidual:  # fmt: skip
    """A Q_multi's network (R, for a residual one) over ``n_inputs`` and ``n_actions``: a QNetwork over the
    team, or over ``residual_over``'s groups (:data:`RESIDUAL_TERMS`) of ``num_robots`` robots, shared."""
    size = RESIDUAL_TERMS[residual_over]
    if size is None:
        return QNetwork(n_inputs, n_actions, hidden, dueling)
    actions = round(n_actions ** (1 / num_robots))
    net = QNetwork(size * n_inputs // num_robots, actions**size, hidden, dueling)
    return FactoredResidual(net, num_robots, size)


QFunction = QNetwork | SupportedQNetwork | ResidualQNetwork  # what acts (BCQ's may restrict a residual)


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

    def restrict(self, q: QNetwork | ResidualQNetwork) -> SupportedQNetwork:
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
