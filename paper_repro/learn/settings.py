"""The settings of the DQN update: the learner keys of an experiment, each with its one default.

:class:`LearnerSettings` holds the keys an experiment sets (``config.Experiment`` inherits them; a
config file states one only where an experiment changes it) with the calibrated defaults of
``config/paper.yaml``'s experiments; where a default is not Table 2 / eq. 4 its docstring says what the
paper has and why it differs. The ``*_paper_as_written`` experiments of ``config/extensions.yaml`` restore
eq. 4 and Table 2 exactly. :class:`UpdateSettings` adds what no experiment sets (the Huber delta, Adam's
betas and epsilon) and is what a learner takes (``learn.learner``). No torch here: the workflow reads
the config through this module.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

LOSSES = ("mse", "huber")
CONSERVATIVE_DATA = ("all", "demonstrations")


@dataclass(frozen=True, kw_only=True)
class LearnerSettings:
    """The learner keys of an experiment (``config/README.md``), validated; the defaults are the calibrated
    ones (``config/paper.yaml``): eq. 4 and Table 2 except where eq. 4 as written collapses or the paper is
    silent (docs/results.md, docs/findings.md), and every term beyond the paper off."""

    gamma: float = 0.97
    """Discount factor gamma, in [0, 1] (Table 2: 0.999, at which the action gap vanishes and every run
    collapses: docs/findings.md)."""
    lr: float = 1e-4
    """Adam learning rate (Table 2: 0.001; calibrated, docs/results.md)."""
    loss: str = "huber"
    """``mse``: the squared TD error, eq. 4 as written; ``huber``: its Huber loss (``F.huber_loss``; at delta
    1 the error clipping of the DQN of the paper's ref. 22)."""
    double_dqn: bool = True
    """Double-DQN targets (the paper's ref. 25: the argmax by the online net, the value by the target net)
    instead of eq. 4's max over the target network."""
    grad_clip: float | None = 10.0
    """Maximum global L2 norm of the gradient (``torch.nn.utils.clip_grad_norm_``), ``None`` for no
    clipping (eq. 4 as written)."""
    conservative_alpha: float = 0.0
    """Weight of the CQL(H) term added to the loss (Kumar et al. 2020; beyond the paper, 0: off): keeps Q of
    the joint actions the data never took below those it took (docs/findings.md, policy reuse)."""
    advantage_alpha: float = 0.0
    """alpha of the advantage-learning target (Bellemare et al. 2016; beyond the paper, 0: off), in [0, 1):
    the target loses alpha (max_b Q^-(s, b) - Q^-(s, a)), which keeps the action gap open as Q converges."""
    n_step: int = 5
    """n of the n-step returns stored in the replay (``learn.nstep``; beyond the paper): the bootstrap is
    discounted by gamma^n; 1 is eq. 4's one-step target."""
    conservative_data: str = "all"
    """The transitions the CQL(H) term covers: ``all``, or ``demonstrations``: those whose action Q_single
    chose (policy reuse), where eq. 4's max over joint actions it never took extrapolates."""
    demo_margin_weight: float = 0.0
    """lambda of DQfD's large-margin loss on the demonstrations (Hester et al. 2018; beyond the paper,
    0: off): Q_single's joint action is kept ``demo_margin`` above every other of its state."""
    demo_margin: float = 0.05
    """l of the large-margin loss (DQfD: 0.8, for rewards clipped to +-1; eq. 7 pays 1 for a success, and
    0.05 is about 5 action gaps of Q_single, a sixth of mean Q)."""
    bcq_threshold: float = 0.0
    """tau of discrete BCQ (Fujimoto et al. 2019: 0.3; beyond the paper, 0: off), in [0, 1): the target's
    max runs only over the actions that a behaviour-cloning network of the memory gives at least tau
    times the probability of the likeliest one."""
    residual_l2: float = 0.0
    """Weight of an L2 term mean_batch,a R(s, a)^2 that pulls a residual Q_multi's R towards zero, so that
    Q_multi = P + R leaves the frozen pair P only where the data says so (beyond the paper, 0: off; needs
    ``residual_prior``)."""
    residual_l2_centred: bool = False
    """Whether the L2 term pulls R(s, a) - mean_b R(s, b) instead of R(s, a): only how R reorders the joint
    actions, leaving free the state value that a prior without one (``residual_prior: advantages``) needs
    R to learn, which the plain term shrinks (an R flat in a settles at 1 / (1 + 2 lambda) of what the TD
    target asks, y - P(s, a); docs/findings.md). Needs ``residual_l2`` > 0."""
    kickstart_weight: float = 0.0
    """lambda of kickstarting (Schmitt et al. 2018; beyond the paper, 0: off): the loss gains lambda psi
    mean_batch KL(pi_pair(s) || softmax(Q_multi(s, .) / tau)) on every replayed state, pi_pair =
    softmax(Q_single(s1, .) / tau) x softmax(Q_single(s2, .) / tau) over all 36 joint actions, annealed
    by psi (Algorithm 2: 1 to 0 over M; policy reuse)."""
    kickstart_temperature: float = 0.01
    """tau of kickstarting's two softmaxes, in units of Q (0.01: about one action gap of Q_single)."""

    def __post_init__(self) -> None:
        if not 0.0 <= self.gamma <= 1.0:
            raise ValueError(f"gamma must be in [0, 1], got {self.gamma!r}")
        if not self.lr > 0.0:
            raise ValueError(f"lr must be > 0, got {self.lr!r}")
        if self.loss not in LOSSES:
            raise ValueError(f"loss must be one of {LOSSES}, got {self.loss!r}")
        if self.grad_clip is not None and not self.grad_clip > 0.0:
            raise ValueError(f"grad_clip must be None or > 0, got {self.grad_clip!r}")
        if not self.conservative_alpha >= 0.0:
            raise ValueError(f"conservative_alpha must be >= 0, got {self.conservative_alpha!r}")
        if isinstance(self.n_step, bool) or not isinstance(self.n_step, int) or self.n_step < 1:
            raise ValueError(f"n_step must be an integer >= 1, got {self.n_step!r}")
        if self.conservative_data not in CONSERVATIVE_DATA:
            raise ValueError(
                f"conservative_data must be one of {CONSERVATIVE_DATA}, got {self.conservative_data!r}"
            )
        if not self.demo_margin_weight >= 0.0:
            raise ValueError(f"demo_margin_weight must be >= 0, got {self.demo_margin_weight!r}")
        if not self.demo_margin >= 0.0:
            raise ValueError(f"demo_margin must be >= 0, got {self.demo_margin!r}")
        if not 0.0 <= self.bcq_threshold < 1.0:
            raise ValueError(f"bcq_threshold must be in [0, 1), got {self.bcq_threshold!r}")
        if not 0.0 <= self.advantage_alpha < 1.0:
            raise ValueError(f"advantage_alpha must be in [0, 1), got {self.advantage_alpha!r}")
        if not self.residual_l2 >= 0.0:
            raise ValueError(f"residual_l2 must be >= 0, got {self.residual_l2!r}")
        if self.residual_l2_centred and not self.residual_l2 > 0.0:
            raise ValueError("residual_l2_centred needs residual_l2 > 0 (the L2 term it centres)")
        if not self.kickstart_weight >= 0.0:
            raise ValueError(f"kickstart_weight must be >= 0, got {self.kickstart_weight!r}")
        if not self.kickstart_temperature > 0.0:
            raise ValueError(f"kickstart_temperature must be > 0, got {self.kickstart_temperature!r}")


@dataclass(frozen=True, kw_only=True)
class UpdateSettings(LearnerSettings):
    """Settings of one DQN gradient step: the learner keys and what no experiment sets (torch's Adam
    defaults, the Huber delta of Mnih et al. 2015)."""

    huber_delta: float = 1.0
    """Huber delta: 0.5 td^2 for |td| <= delta, delta (|td| - delta / 2) beyond (loss="huber" only)"""
    adam_betas: tuple[float, float] = (0.9, 0.999)
    """Adam (beta1, beta2) (torch defaults)"""
    adam_eps: float = 1e-8
    """Adam epsilon (torch default)"""

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.huber_delta > 0.0:
            raise ValueError(f"huber_delta must be > 0, got {self.huber_delta!r}")
        if len(self.adam_betas) != 2 or not all(0.0 <= b < 1.0 for b in self.adam_betas):
            raise ValueError(f"adam_betas must be two values in [0, 1), got {self.adam_betas!r}")
        if not self.adam_eps >= 0.0:
            raise ValueError(f"adam_eps must be >= 0, got {self.adam_eps!r}")

    @classmethod
    def from_experiment(cls, experiment: LearnerSettings) -> UpdateSettings:
        """The learner keys of ``experiment`` (a ``config.Experiment``), copied by name; the settings no
        experiment sets at their defaults."""
        return cls(**{f.name: getattr(experiment, f.name) for f in dataclasses.fields(LearnerSettings)})
