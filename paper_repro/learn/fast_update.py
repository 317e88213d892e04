"""The fast DQN update (``update: fast``, the default): :class:`FastLearner`.

The arithmetic of ``learn.reference_update.reference_update`` for what the workflow's tables train (eq. 4
with MSE or Huber, double DQN, n-step returns, gradient clipping, and a residual Q_multi on the frozen
pair with its L2 term) written out by hand (forward and backward without autograd) into buffers allocated
once, exploiting that dL/dQ(s, .) is nonzero only in the action column; all parameters of a network are
views into one flat tensor, so gradient clipping is two vector ops and Adam is the single fused kernel of
``torch.optim.Adam(fused=True)``. It is tested equal to the reference (float32 tolerance). The terms the
screens tried beyond them (advantage learning, a dueling head, CQL(H), the large margin, discrete BCQ,
kickstarting) are written once, in the reference: ``learn.updates.learner_class`` runs an experiment
that sets one on the reference update. An R summed over groups of robots (``residual_over``) has its own fast
update, ``learn.fast_factored``, on this one's parameters, products, clipping and Adam.

Speed (CPU, one torch thread, batch 512: ``paper_repro.bench.learn`` on the workflow's networks, side
by side): Q_single (36-256-256-256-6) about 1.1x the time of the update's own matrix products alone, the
Q_multi of the paper's method (72-64-64-36) about 1.6x, its residual remedy about 1.9x, IQL's two
36-64-64-6 learners about 1.5x; the reference is 2.6-3.4x slower on the 64-wide networks, 1.2-1.3x on
Q_single's. What a 64-wide update spends beyond its products is mostly the dispatch of its 50-60 ATen
calls (about 4.5 us each on the 2-core machine, measured on the same calls with 2-unit layers: a third
of Q_multi's products), hence the step in inference mode, the prior of [s; s'] in one pass and no call
a setting does not need. One torch thread is the robust choice on a small machine (two threads are
barely faster and collapse when another process is busy).
"""

from __future__ import annotations

import dataclasses
import math

import torch
from torch import nn

from paper_repro.learn.learner import UPDATE_STATS, Learner
from paper_repro.learn.networks import FactoredResidual, QNetwork
from paper_repro.learn.settings import UpdateSettings

_ALIGN = 16  # floats; each weight/bias block of the flat buffer starts on a 64-byte boundary
_MEAN, _SUM = 1, 2  # aten loss reduction codes for 'mean' and 'sum'
# The aten ops of autograd's backward, bound once (each lookup through torch.ops costs a call's worth)
_MSE_BACKWARD = torch.ops.aten.mse_loss_backward.grad_input
_HUBER_BACKWARD = torch.ops.aten.huber_loss_backward.out
_HUBER = torch.ops.aten.huber_loss.default  # F.huber_loss's op, without its wrapper
_RELU_BACKWARD = torch.ops.aten.threshold_backward.grad_input


def _round_up(n: int) -> int:
    return -(-n // _ALIGN) * _ALIGN


def _bind_flat(net: QNetwork, flat: torch.Tensor, offsets: list[tuple[int, int]]) -> None:
    """Make the parameters of ``net`` views into ``flat`` (after copying their values in)."""
    for layer, (w_off, b_off) in zip(net.linear_blocks(), offsets, strict=True):
        for name, off in (("weight", w_off), ("bias", b_off)):
            p = getattr(layer, name)
            view = flat[off : off + p.numel()].view_as(p)
            view.copy_(p.detach())
            setattr(layer, name, nn.Parameter(view, requires_grad=False))


class FastLearner(Learner):
    """Online + target Q-networks, Adam state and the fast hand-written DQN step of eq. 4.

    The update is the arithmetic of ``reference_update`` without autograd: every intermediate goes
    to a buffer allocated once per batch size; parameters, gradients and Adam moments are flat tensors
    (each layer's weight and bias are views into them, also behind ``online`` / ``target``), so clipping
    and Adam are a few vector ops; the logging statistics accumulate on the device, so :meth:`update`
    never waits for the device. Works on any torch device (CPU tuned).

    ``IMPLEMENTS``: the settings this update knows (the workflow's tables'); any other set away from its
    default (a term of ``reference_update`` only), a dueling head or a teacher is refused here:
    ``learn.updates.learner_class`` runs such an experiment on the reference update.
    """

    IMPLEMENTS = frozenset(
        {
            "gamma", "lr", "loss", "huber_delta", "double_dqn", "grad_clip", "n_step", "residual_l2",
            "residual_l2_centred", "residual_over", "adam_betas", "adam_eps",
        }
    )  # fmt: skip
    STATE_KEYS = ("online", "target", "exp_avg", "exp_avg_sq", "step", "stat_sum")

    @classmethod
    def unimplemented(cls, settings: UpdateSettings, dueling: bool = False) -> list[str]:
        """What of ``settings`` (and a dueling head) this update does not implement: the learner keys off
        their defaults that are not in :data:`IMPLEMENTS`, and ``dueling``."""
        keys = [
            f.name
            for f in dataclasses.fields(settings)
            if f.name not in cls.IMPLEMENTS and getattr(settings, f.name) != f.default
        ]
        return [*keys, "dueling"] if dueling else keys

    FACTORED = False  # whether R is a sum over groups of robots (learn.fast_factored)

    def _build(self) -> None:
        unknown = self.unimplemented(self.settings, self.dueling)
        if unknown:
            raise ValueError(
                f"the fast update does not implement {', '.join(unknown)}: use update: reference"
            )
        if (self.settings.residual_over != "team") != self.FACTORED:
            raise ValueError(
                f"residual_over {self.settings.residual_over!r} is not {type(self).__name__}'s: "
                "learn.updates.learner_class picks the fast learner of each"
            )
        self._flat_networks()
        self._parameter_views()
        f32 = {"dtype": torch.float32, "device": self.device}
        self._one = torch.ones((), **f32)  # dL/dL, fed to the loss backward ops
        # Per-update stats [loss sum, Q(s,a) sum, max Q, grad norm, action gap sum], their running sums.
        self._stat_step = torch.zeros(len(UPDATE_STATS), **f32)
        self._stat = list(self._stat_step)  # 0-dim views, written with out=
        self._stat_sum = torch.zeros(len(UPDATE_STATS), **f32)
        self._clip_coef = torch.zeros((), **f32)  # clip_grad_norm_'s max_norm / (norm + 1e-6), at most 1
        self._batch_size = -1

    def _flat_networks(self) -> None:
        """The online and target nets with their parameters in flat buffers (and the gradient's, Adam's):
        the construction order of the reference learner (the same initial weights)."""
        f32 = {"dtype": torch.float32, "device": self.device}
        # Flat layout: [W_0 | b_0 | W_1 | b_1 | ... (| w_V | b_V)], each block 64-byte aligned.
        online = self._new_network()
        # the MLP that runs: the network itself, or the one a factored R shares by its groups (G rows a state)
        mlp = online.net if isinstance(online, FactoredResidual) else online
        self._groups = len(online.groups) if isinstance(online, FactoredResidual) else 1
        self._mlp_inputs, self._mlp_actions = mlp.n_inputs, mlp.n_actions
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
        self.online = online
        _bind_flat(self.online, self._theta, self._offsets)
        self.target = self._new_network()
        _bind_flat(self.target, self._theta_target, self._offsets)
        self.sync_target()
        self.behaviour = None  # discrete BCQ's G: the reference update's

    def _parameter_views(self) -> None:
        """Plain-tensor views used by the update: (W, b) per layer, W^T for the forward, (dW, db)."""
        self._w = self._views(self._theta)
        self._wt = [(w.t(), b) for w, b in self._w]
        self._wt_target = [(w.t(), b) for w, b in self._views(self._theta_target)]
        self._dw = self._views(self._grad)

    def _views(self, flat: torch.Tensor) -> list[tuple[torch.Tensor, torch.Tensor]]:
        """(weight (out, in), bias (out,)) views of every Linear block in a flat buffer."""
        out = []
        for layer, (w_off, b_off) in zip(self.online.linear_blocks(), self._offsets, strict=True):
            w = flat[w_off : w_off + layer.weight.numel()].view(layer.weight.shape)
            out.append((w, flat[b_off : b_off + layer.bias.numel()]))
        return out

    def _alloc(self, b: int) -> None:
        """Allocate the work buffers for batch size ``b`` and the views the update walks through."""
        f32 = {"dtype": torch.float32, "device": self.device}
        s, g = self.settings, self._groups
        rows = 2 * b if s.double_dqn else b  # the online net runs on [s; s'] for double DQN
        widths = (*self.hidden, self._mlp_actions)
        self._x = torch.empty(rows, self.n_inputs, **f32)
        # the MLP's rows: those of the states, or (a factored R) G rows a state, one for each group
        self._act = [torch.empty(rows * g, w, **f32) for w in widths]  # online net: post-ReLU, then Q
        self._act_target = [torch.empty(b * g, w, **f32) for w in widths]
        self._best = torch.empty(b, 1, dtype=torch.int64, device=self.device)
        self._q_next, self._not_done, self._y, self._q_sa, self._dq_sa = (
            torch.empty(b, **f32) for _ in range(5)
        )
        # the action gap: best Q(s, .), the best action, Q without it, and its best (the second best)
        self._q_best, self._q_second = torch.empty(b, 1, **f32), torch.empty(b, 1, **f32)
        self._best_s = torch.empty(b, 1, dtype=torch.int64, device=self.device)
        # stat sums -> means; with MSE the loss slot holds sum(dq_sa^2) = (4 / b^2) sum(td^2)
        loss_scale = b / 4.0 if s.loss == "mse" else 1.0 / b
        self._stat_scale = torch.tensor([loss_scale, 1.0 / b, 1.0, 1.0, 1.0 / b], **f32)
        self._alloc_prior(b)
        self._alloc_joint(b, rows)
        self._q_next_col, self._q_sa_col, self._dq_sa_col = (
            t.view(b, 1) for t in (self._q_next, self._q_sa, self._dq_sa)
        )
        # Backward plan, last layer first: (g, g^T, layer input (None: obs), dW, db, W, dL/d(input)),
        # g being dL/d(pre-activation) of the layer (dL/dQ(s, .) for the last one).
        grads = [torch.empty(b * g, w, **f32) for w in widths]
        self._backward = []
        for i in range(len(widths) - 1, -1, -1):
            h_in, g_in = (self._act[i - 1][: b * g], grads[i - 1]) if i > 0 else (None, None)
            self._backward.append((grads[i], grads[i].t(), h_in, *self._dw[i], self._w[i][0], g_in))
        self._batch_size = b

    def _alloc_joint(self, b: int, rows: int) -> None:
        """The joint Q's buffers: the online net's Q of its rows ([s; s'] for double DQN) and the target
        net's (their last layers' outputs), the action gap's masked copy, R(s, .) for the L2 term, and a
        residual Q_multi's P of [s; s'] with the views of its outer sums (:meth:`_combine_prior`)."""
        f32 = {"dtype": torch.float32, "device": self.device}
        self._q_rows, self._q_target = self._act[-1], self._act_target[-1]
        self._q, self._q_next_online = self._q_rows[:b], self._q_rows[b:]  # double DQN: Q(s', .) online
        self._x_s = self._x[:b]
        self._q_masked = torch.empty(b, self.n_actions, **f32)
        self._r = torch.empty(b, self.n_actions, **f32)  # a residual Q_multi's R(s, .), for its L2 term
        self._r_mean = torch.empty(b, 1, **f32)  # mean_a R(s, a), for the centred L2 term
        if self.prior is None:
            return
        robots, actions = self.prior.num_robots, self.prior.q_single.n_actions
        q = self._advantages if self.prior.kind in ("mean_advantages", "advantages") else self._values_3d
        # the outer sums, the first robot's action most significant: (joint so far, robot k, their sum)
        self._outer_sums = []
        joint = q[:, 0]
        for k in range(1, robots):
            out = torch.empty(2 * b, actions ** (k + 1), **f32)
            self._outer_sums.append((joint[:, :, None], q[:, k][:, None, :], out.view(2 * b, -1, actions)))
            joint = out
        self._joint = joint
        self._p = torch.empty(2 * b, self.n_actions, **f32)
        self._p_s, self._p_next = self._p[:b], self._p[b:]

    def _alloc_prior(self, b: int) -> None:
        """A residual Q_multi's buffers: the robots' Q_single values of [s; s'], their maxima, advantages
        and P's offset (:meth:`_combine_prior`; P's table itself: :meth:`_alloc_joint`)."""
        if self.prior is None:
            return
        f32 = {"dtype": torch.float32, "device": self.device}
        robots, actions = self.prior.num_robots, self.prior.q_single.n_actions
        self._values = torch.empty(2 * b, robots * actions, **f32)
        self._values_3d = self._values.view(2 * b, robots, actions)
        self._value_max = torch.empty(2 * b, robots, 1, **f32)
        self._value_argmax = torch.empty(2 * b, robots, 1, dtype=torch.int64, device=self.device)
        self._advantages = torch.empty(2 * b, robots, actions, **f32)
        self._offset = torch.zeros(2 * b, 1, **f32)

    def _combine_prior(self, robot_values: torch.Tensor, next_robot_values: torch.Tensor) -> None:
        """P(s) and P(s') into ``_p`` (rows [s; s']): ``PairPrior.combine`` op for op, into the buffers,
        on both halves at once (each row's own arithmetic: the same bits)."""
        kind = self.prior.kind
        torch.cat((robot_values, next_robot_values), out=self._values)
        if kind in ("mean_advantages", "advantages"):
            values = self._values_3d
            torch.max(values, dim=2, keepdim=True, out=(self._value_max, self._value_argmax))
            torch.sub(values, self._value_max, out=self._advantages)  # each robot's advantages
            if kind == "mean_advantages":
                torch.mean(self._value_max, dim=1, out=self._offset)  # and the robots' mean value
        for joint, robot, out in self._outer_sums:
            torch.add(joint, robot, out=out)
        if kind == "mean":
            torch.div(self._joint, self.prior.num_robots, out=self._joint)
        torch.add(self._joint, self._offset, out=self._p)

    @staticmethod
    def _forward(weights: list, x: torch.Tensor, acts: list) -> None:
        """MLP forward into the activation buffers (ReLU in place; none after the last layer)."""
        h = x
        for (w_t, b), out in zip(weights, acts, strict=True):
            torch.addmm(b, h, w_t, out=out)
            if out is acts[-1]:
                break
            out.relu_()
            h = out

    def update(
        self,
        obs: torch.Tensor,
        actions: torch.Tensor,
        rewards: torch.Tensor,
        next_obs: torch.Tensor,
        terminated: torch.Tensor,
        demonstration: torch.Tensor | None = None,
        robot_values: torch.Tensor | None = None,
        next_robot_values: torch.Tensor | None = None,
    ) -> None:
        """One gradient step of eq. 4 on a batch of tensors on the learner's device.

        obs, next_obs float32 (B, n_inputs); actions int64 (B,); rewards float32 (B,); terminated bool or
        float32 (B,) (nonzero: terminal, no bootstrap); demonstration bool or float32 (B,) (nonzero:
        Q_single chose the action; none of this update's terms reads it); robot_values, next_robot_values
        float32 (B, R * 6): Q_single of each robot on s and s', which a prior needs. The loss is the batch
        mean of the squared TD error (or of its Huber loss) plus the terms of the settings; same result as
        ``reference_update``.
        """
        self._check_batch(obs, actions, rewards, next_obs, terminated, demonstration)
        if self.prior is not None and (robot_values is None or next_robot_values is None):
            raise ValueError("a prior needs the batch's robot_values and next_robot_values")
        self._step(obs, actions, rewards, next_obs, terminated, robot_values, next_robot_values)

    @torch.inference_mode()
    def _step(
        self, obs: torch.Tensor, actions: torch.Tensor, rewards: torch.Tensor, next_obs: torch.Tensor,
        terminated: torch.Tensor, robot_values: torch.Tensor | None, next_robot_values: torch.Tensor | None,
    ) -> None:  # fmt: skip
        """The step of :meth:`update` on a checked batch, in inference mode: no op of it pays for autograd's
        bookkeeping (the same kernels; the work buffers, allocated here, are inference tensors)."""
        b = obs.shape[0]
        if b != self._batch_size:
            self._alloc(b)
        a = actions.view(b, 1)
        x = self._forward_pass(obs, next_obs, robot_values, next_robot_values)
        y = self._td_target(rewards, terminated)
        self._loss(y, a)
        sparse = self._loss_gradient(a)
        self._backward_pass(x, actions, sparse)
        self._optimizer_step()

    def _check_batch(
        self, obs: torch.Tensor, actions: torch.Tensor, rewards: torch.Tensor, next_obs: torch.Tensor,
        terminated: torch.Tensor, demonstration: torch.Tensor | None,
    ) -> None:  # fmt: skip
        """Check every shape and the actions' dtype."""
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

    def _forward_pass(
        self, obs: torch.Tensor, next_obs: torch.Tensor, robot_values: torch.Tensor | None,
        next_robot_values: torch.Tensor | None,
    ) -> torch.Tensor:  # fmt: skip
        """Online net on s (for double DQN on [s; s'], one 2B batch), target net on s'; a residual Q_multi
        adds the prior P to each (R's Q-values become P + R; ``_r`` keeps R(s, .) for the L2 term). Returns
        the online net's input of the rows of s."""
        s = self.settings
        x = torch.cat((obs, next_obs), out=self._x) if s.double_dqn else obs
        self._forward(self._wt, x, self._act)
        self._forward(self._wt_target, next_obs, self._act_target)
        if self.prior is not None:
            self._combine_prior(robot_values, next_robot_values)
            if s.residual_l2 > 0.0:
                self._r.copy_(self._q)
            if s.double_dqn:
                self._q_rows.add_(self._p)  # the rows [s; s'] of both
            else:
                self._q.add_(self._p_s)
            self._q_target.add_(self._p_next)
        return self._x_s if s.double_dqn else obs

    def _td_target(self, rewards: torch.Tensor, terminated: torch.Tensor) -> torch.Tensor:
        """y = r + gamma^n (1 - terminated) Q_target(s', a*); a* = argmax of the target / online net; n > 1:
        the batch holds n-step returns (learn.nstep), n = 1 is eq. 4."""
        s = self.settings
        self._bootstrap_value()
        torch.logical_not(terminated, out=self._not_done)
        return torch.addcmul(rewards, self._q_next, self._not_done, value=s.gamma**s.n_step, out=self._y)

    def _bootstrap_value(self) -> None:
        """Q_target(s', a*) into ``_q_next``: a* the online net's argmax (double DQN) or the target's."""
        if self.settings.double_dqn:
            torch.argmax(self._q_next_online, dim=1, keepdim=True, out=self._best)
            torch.gather(self._q_target, 1, self._best, out=self._q_next_col)
        else:
            torch.amax(self._q_target, dim=1, keepdim=True, out=self._q_next_col)

    def _loss(self, y: torch.Tensor, a: torch.Tensor) -> None:
        """dL/dQ(s, a) by the aten loss backward ops (the arithmetic of autograd), the loss itself, and the
        statistics of the step (the action gap: the max of Q with the best action's column, the first
        among ties, set to -inf; twice as fast as topk at 36 actions)."""
        s, stat = self.settings, self._stat
        self._gather_q_sa(a)
        q_sa, dq_sa = self._q_sa, self._dq_sa
        if s.loss == "mse":
            _MSE_BACKWARD(self._one, q_sa, y, _MEAN, grad_input=dq_sa)
            torch.dot(dq_sa, dq_sa, out=stat[0])  # dq_sa = 2 td / b
        else:
            _HUBER_BACKWARD(self._one, q_sa, y, _MEAN, s.huber_delta, grad_input=dq_sa)
            stat[0].copy_(_HUBER(q_sa, y, _SUM, s.huber_delta))
        torch.sum(q_sa, dim=0, out=stat[1])
        self._max_and_gap()

    def _gather_q_sa(self, a: torch.Tensor) -> None:
        """Q(s, a) of the batch into ``_q_sa``."""
        torch.gather(self._q, 1, a, out=self._q_sa_col)

    def _max_and_gap(self) -> None:
        """The statistics max Q(s, .) and the summed action gap of the batch."""
        q, stat = self._q, self._stat
        torch.amax(q, out=stat[2])
        torch.amax(q, dim=1, keepdim=True, out=self._q_best)
        torch.argmax(q, dim=1, keepdim=True, out=self._best_s)
        self._q_masked.copy_(q).scatter_(1, self._best_s, -math.inf)
        torch.amax(self._q_masked, dim=1, keepdim=True, out=self._q_second)
        torch.sum(self._q_best.sub_(self._q_second), dim=(0, 1), out=stat[4])

    def _loss_gradient(self, a: torch.Tensor) -> bool:
        """dL/dQ(s, .) into the first backward buffer: dq_sa in column a; a residual Q_multi's L2 term adds
        2 lambda_R / (b A) R(s, .) to every row (dL/dR is dL/dQ: P is constant; centred: R(s, .) - mean_a
        R(s, a), the deviations summing to zero over a). Returns whether it is nonzero only in column a
        (the sparse backward)."""
        s, b = self.settings, self._batch_size
        g_q = self._backward[0][0]
        g_q.zero_().scatter_(1, a, self._dq_sa_col)
        if s.residual_l2 > 0.0:
            if s.residual_l2_centred:
                torch.mean(self._r, dim=1, keepdim=True, out=self._r_mean)
                self._r.sub_(self._r_mean)
            g_q.add_(self._r, alpha=2.0 * s.residual_l2 / (b * self.n_actions))
        return not s.residual_l2 > 0.0

    def _backward_pass(self, obs: torch.Tensor, actions: torch.Tensor, sparse: bool) -> None:
        """Per layer, last first: dW = g^T h, db = sum g, and the ReLU-masked gradient of the layer input.
        With a sparse dL/dQ the last layer's input gradient dL/dQ @ W is the row W[a] times dq_sa
        (exactly)."""
        for i, (g, g_t, h_in, dw, db, w, g_in) in enumerate(self._backward):
            h = obs if h_in is None else h_in
            torch.mm(g_t, h, out=dw)
            torch.sum(g, dim=0, out=db)
            if g_in is None:
                break
            if i == 0 and sparse:
                torch.index_select(w, 0, actions, out=g_in).mul_(self._dq_sa_col)
            else:
                torch.mm(g, w, out=g_in)
            _RELU_BACKWARD(g_in, h_in, 0.0, grad_input=g_in)

    def _optimizer_step(self) -> None:
        """The global gradient norm (pre-clip, logged) and clip_grad_norm_'s scaling, the statistics into
        their running sums, and Adam on the flat buffers: the one fused kernel of
        ``torch.optim.Adam(fused=True)``."""
        s, grad = self.settings, self._grad
        norm = torch.linalg.vector_norm(grad, out=self._stat[3])
        if s.grad_clip is not None:  # clamp(max_norm / (norm + 1e-6), max=1): the reciprocal times max_norm
            coef = torch.add(norm, 1e-6, out=self._clip_coef)
            grad.mul_(coef.reciprocal_().mul_(s.grad_clip).clamp_(max=1.0))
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

    def _pop_stat_sums(self) -> list[float]:
        sums = self._stat_sum.tolist()
        self._stat_sum.zero_()
        return sums

    def _own_state(self) -> dict:
        """Both nets, Adam moments and step count, and the statistics' sums, as CPU tensors."""
        return {
            "online": self._theta.cpu().clone(),
            "target": self._theta_target.cpu().clone(),
            "exp_avg": self._exp_avg.cpu().clone(),
            "exp_avg_sq": self._exp_avg_sq.cpu().clone(),
            "step": int(self._adam_step.item()),
            "stat_sum": self._stat_sum.cpu().clone(),
        }

    def _load_own(self, sd: dict) -> None:
        for key, buf in (
            ("online", self._theta),
            ("target", self._theta_target),
            ("exp_avg", self._exp_avg),
            ("exp_avg_sq", self._exp_avg_sq),
        ):
            buf.copy_(sd[key])
        self._adam_step.fill_(int(sd["step"]))
        self._stat_sum.copy_(sd["stat_sum"])
