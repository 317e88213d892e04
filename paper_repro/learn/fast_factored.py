"""The fast update of a residual Q_multi whose R is a sum over groups of robots (``residual_over: pairs`` or
``robots``; ``learn.networks.FactoredResidual``): :class:`FactoredFastLearner`.

The arithmetic of ``learn.reference_update.reference_update`` for such an R, by hand as
``learn.fast_update.FastLearner`` writes the team's (tested equal). The shared network runs on G rows a
state, one for each group (3 or 6 pairs of three or four robots); what the update needs of the joint
table of 6^N actions is built once per row, from the groups' tables, in the transposed layout
(joint action, then batch: the batch is the inner, contiguous axis of every broadcast and reduction,
which is what makes the 1296 columns of four robots cheap):

* the joint Q of the online net's rows (Q(s, .) for the loss's statistics, Q(s', .) for double DQN's
  argmax, found in two levels), each robot's term of the prior P folded into one group's table first
  (at 36 numbers a row, not 6^N); the target's value at the argmax is the sum of its groups' columns
  there (its joint table is built only for eq. 4's max, without double DQN);
* the TD error's gradient goes straight to the column a_i * 6 + a_j of each group's table (every group
  of the joint action a takes part in Q(s, a)), and the L2 term pulls each group's own table (its
  centred form on its own mean), so that no gradient of the joint table is ever formed.

The time of one update then grows with the number of groups, as the shared network's products do, plus
a few passes over the 6^N x B joint tables (``bench learn``).
"""

from __future__ import annotations

import math

import torch

from paper_repro.learn.fast_update import FastLearner
from paper_repro.learn.networks import FactoredResidual


class FactoredFastLearner(FastLearner):
    """:class:`FastLearner` for an R summed over groups of robots (module docstring): the same flat
    parameters, MLP forward and backward, clipping and Adam; its own joint tables, bootstrap value,
    statistics and loss gradient."""

    FACTORED = True
    online: FactoredResidual
    target: FactoredResidual

    def _alloc_joint(self, b: int, rows: int) -> None:
        """The groups' inputs, their tables and the joint tables transposed (module docstring), and what
        the gradient of the groups' columns is built from (no table of P: its terms fold into the
        groups')."""
        f32 = {"dtype": torch.float32, "device": self.device}
        i64 = {"dtype": torch.int64, "device": self.device}
        net, g, width = self.online, self._groups, self._mlp_actions
        self._x_groups = torch.empty(rows * g, self._mlp_inputs, **f32)
        self._x_groups_target = torch.empty(b * g, self._mlp_inputs, **f32)
        self._x_s = self._x_groups[: b * g]
        self._terms_t = torch.empty(g * width, rows, **f32)  # each group's table of each row, transposed
        self._terms_target_t = torch.empty(g * width, b, **f32)
        self._q_t = torch.empty(self.n_actions, rows, **f32)  # the joint Q of the online net's rows
        if not self.settings.double_dqn:  # eq. 4's max over the target's joint table
            self._q_target_t = torch.empty(self.n_actions, b, **f32)
        self._q_s_t, self._q_next_online_t = self._q_t[:, :b], self._q_t[:, b:]
        # the argmax over the joint actions in two levels: the first robots' actions, then the others'
        lo = net.robot_actions ** (net.num_robots // 2)
        self._levels = (self.n_actions // lo, lo)
        self._level_best = torch.empty(self._levels[0], b, **f32)  # each first level's best
        self._level_row = torch.empty(1, lo, b, **f32)  # the second level under the best first one
        self._hi, self._lo = torch.empty(1, b, **i64), torch.empty(1, b, **i64)
        self._best_row = torch.empty(1, b, **i64)
        self._q_best_row, self._q_second_row = torch.empty(1, b, **f32), torch.empty(1, b, **f32)
        self._other_best = torch.empty(1, b, **f32)
        # the joint action's digits (one per robot, the first most significant) and each group's column
        self._powers = torch.tensor(
            [net.robot_actions ** (net.num_robots - 1 - k) for k in range(net.num_robots)], **i64
        )[:, None]
        self._digits = torch.empty(net.num_robots, b, **i64)
        self._member_digits = torch.empty(g * net.group_size, b, **i64)
        self._columns = torch.empty(g, b, **i64)
        self._rows = torch.empty(g, b, **i64)  # the columns as rows of the transposed groups' tables
        self._group_offsets = torch.arange(g, **i64)[:, None] * width
        self._target_at_best = torch.empty(g, b, **f32)
        self._r = torch.empty(b * g, width, **f32)  # each group's R(s, .) less its mean (the centred pull)
        self._r_mean = torch.empty(b * g, 1, **f32)
        # where each robot's term of P is added: the first group with it, and its place there
        self._folds = [
            next((k, group.index(robot)) for k, group in enumerate(net.groups) if robot in group)
            for robot in range(net.num_robots)
        ]
        self._robot_terms_t = torch.empty(net.num_robots * net.robot_actions, 2 * b, **f32)

    def _forward_pass(
        self, obs: torch.Tensor, next_obs: torch.Tensor, robot_values: torch.Tensor | None,
        next_robot_values: torch.Tensor | None,
    ) -> torch.Tensor:  # fmt: skip
        """The shared network on each group's rows of s (and s' for double DQN), the target's on s'; their
        tables transposed, P folded in, combined into the joint tables. Returns the online net's input of
        the rows of s."""
        s, net, b = self.settings, self.online, obs.shape[0]
        x = torch.cat((obs, next_obs), out=self._x) if s.double_dqn else obs
        net.group_inputs(x, out=self._x_groups)
        net.group_inputs(next_obs, out=self._x_groups_target)
        self._forward(self._wt, self._x_groups, self._act)
        self._forward(self._wt_target, self._x_groups_target, self._act_target)
        rows = x.shape[0]
        self._terms_t.copy_(self._act[-1].view(rows, -1).t())
        self._terms_target_t.copy_(self._act_target[-1].view(b, -1).t())
        self._robot_terms(robot_values, next_robot_values)
        self._fold(self._terms_t, self._robot_terms_t[:, :rows], self._offset[:rows])
        self._fold(self._terms_target_t, self._robot_terms_t[:, b:], self._offset[b:])
        self._combine_t(self._terms_t, self._q_t)
        if not s.double_dqn:  # its max over the joint actions (double DQN reads the groups' columns)
            self._combine_t(self._terms_target_t, self._q_target_t)
        return self._x_s

    def _robot_terms(self, robot_values: torch.Tensor, next_robot_values: torch.Tensor) -> None:
        """Each robot's term of P of [s; s'], transposed (robot and action, then row), and P's offset
        (``PairPrior.combine``'s arithmetic before its outer sum)."""
        kind, robots = self.prior.kind, self.prior.num_robots
        torch.cat((robot_values, next_robot_values), out=self._values)
        q = self._values_3d
        if kind in ("mean_advantages", "advantages"):
            torch.max(q, dim=2, keepdim=True, out=(self._value_max, self._value_argmax))
            q = torch.sub(q, self._value_max, out=self._advantages)  # each robot's advantages
            if kind == "mean_advantages":
                torch.mean(self._value_max, dim=1, out=self._offset)  # and the robots' mean value
        self._robot_terms_t.copy_(q.view(q.shape[0], -1).t())
        if kind == "mean":
            self._robot_terms_t.div_(robots)

    def _fold(self, terms_t: torch.Tensor, robot_terms_t: torch.Tensor, offset: torch.Tensor) -> None:
        """Each robot's term of P added to the first group's table that has the robot, P's offset (where
        it has one) to the first group's."""
        net, cols = self.online, terms_t.shape[1]
        actions = net.robot_actions
        tables = terms_t.view(self._groups, *(actions,) * net.group_size, cols)
        robot_terms = robot_terms_t.view(net.num_robots, actions, cols)
        for robot, (group, place) in enumerate(self._folds):
            shape = [actions if k == place else 1 for k in range(net.group_size)]
            tables[group].add_(robot_terms[robot].view(*shape, cols))
        if self.prior.kind == "mean_advantages":
            tables[0].add_(offset.view(1, cols))

    def _combine_t(self, terms_t: torch.Tensor, out: torch.Tensor) -> None:
        """The joint table ``(6^N, cols)`` from the groups' tables ``(G * 6^group_size, cols)``, both
        transposed: each broadcast over the other robots' actions, summed in group order."""
        net, cols = self.online, terms_t.shape[1]
        joint = out.view(*(net.robot_actions,) * net.num_robots, cols)
        per_group = terms_t.view(self._groups, -1, cols)
        for k, shape in enumerate(net.broadcast_shapes):
            term = per_group[k].view(*shape[1:], cols)
            if k == 0:
                joint.copy_(term)
            else:
                joint.add_(term)

    def _best_joint(self, q_t: torch.Tensor, second: bool = False) -> None:
        """Over the joint actions of a transposed table ``(6^N, b)``: the best value into ``_q_best_row``,
        its first index into ``_best_row`` (torch.argmax's, the reference's), and with ``second`` the
        second best into ``_q_second_row``. In two levels (the first robots' actions, then the others'),
        which keeps every reduction that tracks an index on 1 / 36 of the table (such a reduction is
        ten times slower than a max over the table's leading axis)."""
        hi, lo = self._levels
        table = q_t.view(hi, lo, q_t.shape[1])
        torch.amax(table, dim=1, out=self._level_best)
        torch.argmax(self._level_best, dim=0, keepdim=True, out=self._hi)
        torch.amax(self._level_best, dim=0, keepdim=True, out=self._q_best_row)
        torch.gather(table, 0, self._hi[:, None, :].expand(1, lo, -1), out=self._level_row)
        torch.argmax(self._level_row, dim=1, out=self._lo)
        torch.add(self._lo, self._hi, alpha=lo, out=self._best_row)
        if second:  # the best of the other first levels, or of the best one's other second levels
            self._level_best.scatter_(0, self._hi, -math.inf)
            torch.amax(self._level_best, dim=0, keepdim=True, out=self._other_best)
            self._level_row.scatter_(1, self._lo[:, None, :], -math.inf)
            torch.amax(self._level_row, dim=1, out=self._q_second_row)
            torch.maximum(self._q_second_row, self._other_best, out=self._q_second_row)

    def _group_columns(self, joint_actions: torch.Tensor) -> None:
        """Each group's column of the joint actions ``(1, b)`` into ``_columns`` ``(G, b)``: the group's
        robots' digits of the joint index (the first robot's most significant), a_i * 6 + a_j for a pair."""
        net, g = self.online, self._groups
        torch.div(joint_actions, self._powers, rounding_mode="floor", out=self._digits)
        self._digits.remainder_(net.robot_actions)
        torch.index_select(self._digits, 0, net.members, out=self._member_digits)
        members = self._member_digits.view(g, net.group_size, -1)
        self._columns.copy_(members[:, 0])
        for k in range(1, net.group_size):
            self._columns.mul_(net.robot_actions).add_(members[:, k])

    def _bootstrap_value(self) -> None:
        """Q_target(s', a*): with double DQN the sum of the target's groups' tables (P folded in) at a*'s
        columns, without its joint table; else the max of that table."""
        q_next = self._q_next.view(1, -1)
        if self.settings.double_dqn:
            self._best_joint(self._q_next_online_t)
            self._group_columns(self._best_row)
            torch.add(self._columns, self._group_offsets, out=self._rows)
            torch.gather(self._terms_target_t, 0, self._rows, out=self._target_at_best)
            torch.sum(self._target_at_best, dim=0, keepdim=True, out=q_next)
        else:
            torch.amax(self._q_target_t, dim=0, keepdim=True, out=q_next)

    def _gather_q_sa(self, a: torch.Tensor) -> None:
        torch.gather(self._q_s_t, 0, a.view(1, -1), out=self._q_sa.view(1, -1))

    def _max_and_gap(self) -> None:
        stat = self._stat
        self._best_joint(self._q_s_t, second=True)
        torch.amax(self._q_best_row, out=stat[2])
        torch.sum(self._q_best_row.sub_(self._q_second_row), dim=(0, 1), out=stat[4])

    def _loss_gradient(self, a: torch.Tensor) -> bool:
        """dL/d(each group's table of s): dq_sa in the column of the joint action a (a_i * 6 + a_j for a
        pair), and the L2 term's 2 lambda_R / (b A_g) R_g(s, .) (centred: less its mean) on every
        column. Dense: returns False."""
        s, b, g = self.settings, self._batch_size, self._groups
        grad = self._backward[0][0]  # (b * G, A_g): the shared network's output rows of s
        self._group_columns(a.view(1, b))
        grad.zero_().view(b, g, -1).scatter_(
            2, self._columns.t()[:, :, None], self._dq_sa.view(b, 1, 1).expand(b, g, 1)
        )
        if s.residual_l2 > 0.0:
            r = self._act[-1][: b * g]
            if s.residual_l2_centred:
                torch.mean(r, dim=1, keepdim=True, out=self._r_mean)
                r = torch.sub(r, self._r_mean, out=self._r)
            grad.add_(r, alpha=2.0 * s.residual_l2 / (b * self._mlp_actions))
        return False
