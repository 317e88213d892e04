"""The settings of a training run: the learner keys of an experiment, each with its one default, and the
keys of everything else the training loop reads.

:class:`LearnerSettings` holds the keys an experiment sets (a config file states one only where an
experiment changes it) with the calibrated defaults of ``config/paper.yaml``'s experiments; where a default
is not Table 2 / eq. 4 its docstring says what the paper has and why it differs. The
``*_paper_as_written`` experiments of ``config/extensions.yaml`` restore eq. 4 and Table 2 exactly.
:class:`TrainingSettings` adds the keys without a default that ``learn.dqn.DQNTraining`` reads (the scene,
the curriculum, the networks, the replay memory, policy reuse); ``config.Experiment``, the workflow-config
layer above ``learn/``, inherits it and adds the run's own keys, so nothing here imports the config.
:class:`UpdateSettings` adds what no experiment sets (the Huber delta, Adam's betas and epsilon) and is
what a learner takes (``learn.learner``). No torch here: the workflow reads the config through this module.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

LOSSES = ("mse", "huber")
CONSERVATIVE_DATA = ("all", "demonstrations")
# What a residual Q_multi's R is a sum over (residual_over): the team (one network over every robot's frames
# and the joint action), each pair of robots, or each robot; the number of robots in each term.
RESIDUAL_TERMS = {"team": None, "pairs": 2, "robots": 1}


def residual_terms(
    num_robots: int, residual_over: str, n_inputs: int, n_actions: int
) -> tuple[int, int, int]:
    """(rows a state, inputs, actions) of the network one update of a Q-network over ``n_inputs`` and
    ``n_actions`` runs: that network, or (an R summed over groups of robots, ``residual_over``) the one
    every group shares, on one row per group (``learn.networks.FactoredResidual``)."""
    size = RESIDUAL_TERMS[residual_over]
    if size is None:
        return 1, n_inputs, n_actions
    actions = round(n_actions ** (size / num_robots))
    return math.comb(num_robots, size), size * n_inputs // num_robots, actions


@dataclass(frozen=True, kw_only=True)
class LearnerSettings:
    """The learner keys of an experiment (``config/README.md``), validated; the defaults are the calibrated
    ones (``config/paper.yaml``): eq. 4 and Table 2 except where eq. 4 as written collapses or the paper is
    silent (docs/collapse.md, docs/archive/old_scene.md), and every term beyond the paper off."""

    gamma: float = 0.97
    """Discount factor gamma, in [0, 1] (Table 2: 0.999, at which the action gap vanishes and every run
    collapses: docs/collapse.md)."""
    lr: float = 1e-4
    """Adam learning rate (Table 2: 0.001; calibrated, docs/archive/old_scene.md)."""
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
    the joint actions the data never took below those it took (docs/policy_reuse.md)."""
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
    target asks, y - P(s, a); docs/residual_q_multi.md). Needs ``residual_l2`` > 0."""
    residual_over: str = "team"
    """What a residual Q_multi's R is a sum over (beyond the paper; ``learn.networks.FactoredResidual``):
    ``team``, one network over every robot's frames and the 6^N joint actions; ``pairs``, one network
    shared by every pair of robots, R = sum_{i<j} R(s_i, s_j, a_i, a_j) (a coordination graph; with two
    robots the team's); ``robots``, one shared by every robot, R = sum_i R(s_i, a_i) (VDN's sum). The L2
    terms then pull each pair's (robot's) own table, summed over them."""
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
        if self.residual_over not in RESIDUAL_TERMS:
            raise ValueError(
                f"residual_over must be one of {tuple(RESIDUAL_TERMS)}, got {self.residual_over!r}"
            )
        if self.residual_l2_centred and not self.residual_l2 > 0.0:
            raise ValueError("residual_l2_centred needs residual_l2 > 0 (the L2 term it centres)")
        if not self.kickstart_weight >= 0.0:
            raise ValueError(f"kickstart_weight must be >= 0, got {self.kickstart_weight!r}")
        if not self.kickstart_temperature > 0.0:
            raise ValueError(f"kickstart_temperature must be > 0, got {self.kickstart_temperature!r}")


@dataclass(frozen=True, kw_only=True)
class TrainingSettings(LearnerSettings):
    """Everything a training run's loop reads (``learn.dqn.DQNTraining``): the learner keys and the keys of
    the scene, the curriculum, the networks, the replay memory and policy reuse (Table 2 plus what the
    paper leaves open). ``config.Experiment`` adds the run's own keys; every field without a default
    comes from the config file."""

    name: str
    """Experiment name, a row of Tables 3-4 (e.g. ``single_region``)."""
    num_robots: int
    """Robots pushing the pallet: 1 (Sec. 7.2) or 2 (Sec. 7.3); beyond the paper 3 or 4
    (docs/many_robots.md)."""
    pallet_mass: float
    """Pallet mass as the paper gives it, in kg: 0.1 (light, one robot) or 0.3 (heavy, two). It names one
    of the simulated pallets, ``scene.pallet.PALLETS`` (the heavy one weighs 60 kg; docs/modelling.md,
    "Modelling decisions"); beyond the paper 0.6 and 1.0 name the pallets of three and four robots."""
    curriculum: str
    """``region``: region growing over H stages (Sec. 6.1); ``none``: the whole arena from the start."""
    learner: str
    """``dqn``: one Q-network over the joint action (Fig. 3); ``iql``: one DQN per robot on its own frames
    and actions, with the shared team reward (independent Q-learning, the paper's ref. 41)."""
    policy_reuse: bool
    """Single- to multi-robot curriculum (Algorithm 2): with probability psi both robots act greedily by a
    pretrained Q_single (``train --reuse-from``)."""
    q_single_source: str
    """Policy reuse: the experiment whose run of the same seed gives Q_single (the workflow passes it as
    ``train --reuse-from``; a direct ``train`` call names the run itself)."""
    reuse_choice: str
    """Who draws the psi coin of Algorithm 2: ``step`` (line 12 as printed: every control step), or
    ``episode`` (once per episode: Q_single drives the whole episode, or Q_multi does); or, beyond the
    paper, no coin: ``jump_start`` (JSRL, Uchendu et al. 2022), Q_single drives the first round(psi T)
    steps of each episode and Q_multi the rest, so Q_multi acts, and is corrected, on the states the
    pair leads it to."""
    reuse_epsilon: float
    """Per-robot exploration of the Q_single branch: each robot's Q_single action is replaced by a random
    one with this probability (0: Algorithm 2, lines 12-15, as printed: greedy)."""
    episodes: int
    """M: training episodes (Table 2: 2000 single, 4000 multi; the calibrated one-robot experiments 4000)."""
    max_steps: int
    """T: control steps before an episode is truncated (Table 2: 1000)."""
    iterations: int
    """L: gradient steps after each finished episode (Table 2: 100 single, 200 multi)."""
    num_envs: int
    """E: environments collecting episodes in parallel; 1 is exactly Algorithm 1."""
    control_period: float
    """Seconds per control step (a multiple of the 0.01 s physics step)."""
    num_stages: int
    """H: region-growing stages (Table 2: 4)."""
    frames: int
    """Consecutive eq. 5 frames of each robot in the Q-network input (Fig. 3: 3 for two robots)."""
    hidden: tuple[int, ...]
    """Hidden layer sizes of the Q-network MLP ("three FC layers", Fig. 3; the calibrated one-robot
    experiments: three of 256)."""
    batch_size: int
    """Mini-batch size (Table 2: 512)."""
    replay_capacity: int
    """Replay memory capacity (Table 2: 1e7); memory grows with what is stored."""
    target_update: int
    """K: finished episodes between copies of the online network into the target (Table 2: 20)."""
    epsilon_initial: float
    """Epsilon at the start of each stage (Table 2: 1.0)."""
    epsilon_final: float
    """Epsilon at the end of each stage (Table 2: 0.1)."""
    dueling: bool
    """A dueling head (Wang et al. 2016; beyond the paper): the hidden layers feed a value output and an
    advantage output, Q = V + A - mean A."""
    q_single_init_steps: int
    """Policy reuse: regression steps that fit Q_multi(S, a1 * 6 + a2) to Q_single(s1, a1) +
    Q_single(s2, a2) on the stored states before the first update (0: off)."""
    residual_prior: str
    """Policy reuse (beyond the paper): ``none``, Q_multi is one network (Fig. 3); otherwise a residual
    Q_multi = P + R, P the frozen Q_single on each robot's own frames combined by this key (``sum``,
    ``mean``, ``mean_advantages`` or ``advantages``: ``learn.networks.PairPrior``) and R a network whose
    output layer starts at zero, so that its greedy policy starts as the pair's."""
    update: str
    """Which implementation of the gradient step runs: ``fast`` (``learn.fast_update.FastLearner``,
    hand-written for the terms the workflow's tables train, 1.2-1.3x faster on Q_single and 2.6-3.1x on the
    64-wide Q_multi; an experiment with another term, a screen's, runs the reference:
    ``learn.updates.learner_class``) or ``reference`` (``learn.reference_update.ReferenceLearner``: autograd
    and ``torch.optim.Adam``, where every term is written once); tested equal."""
    replay_warmup: int
    """Transitions stored before the first gradient step (0: learn from the first episode)."""
    action_noise: float | tuple[float, ...]
    """Eq. 8 sigma on v and w during training (0 in the paper); several values (beyond the paper, training
    under noise: Tessler et al. 2019, action-robust RL): each training episode draws its sigma from them,
    uniformly. The validations during training run in the same noise."""
    wall_penalty: str
    """How a wall contact enters eq. 7: ``replace`` (as printed) or ``add`` (``rules.WALL_PENALTY_MODES``)."""
    wall_penalty_scale: float
    """The factor on eq. 7's two wall penalties, -0.01 (pallet) and -0.005 (robot): 1 as printed; beyond
    the paper, more widens the gap between a pinned robot's way out and pressing on."""
    together_weight: float
    """Beyond the paper (0: eq. 7 as printed): the weight on the rise over each step of how much the robots
    push side by side towards the goal (``rules.together``), a potential's difference added to eq. 7's
    distance terms, against the adjacent-faces deadlock (docs/cooperation.md)."""
    state: str
    """What each robot's frame holds (``rules.frame``): ``paper``, eq. 5's 6 numbers; beyond the paper,
    ``last_action``: and the robot's previous action one-hot (6; zeros in an episode's first frame, as R2D2
    feeds it), ``walls``: and its distances to the four walls ahead, left, behind and right along its own
    axes (4, clipped at 3.5 m, the LDS range), ``last_action_walls``: both; for what learns cooperation,
    ``last_action_pallet_yaw``: and the pallet's yaw relative to its heading (2), ``last_action_partner``:
    and where its partner is and which way it faces (5), ``last_action_pallet_yaw_partner``: both
    (``rules.STATE_PARTS``; a Q_single of ``last_action`` reads the first 12 numbers of each frame)."""
    start_frames: str
    """The older frames of a new episode's frame stack: ``repeat`` its first frame, or ``zeros`` (beyond the
    paper: "just started" then differs from "stuck")."""
    floor_friction: str
    """How the floor holds the pallet (``scene/pallet.py``): ``axes``, MuJoCo's friction on each planar
    joint (the runs of the earlier default; a square, not a circle: two robots cannot push the heavy pallet
    along a world diagonal), or ``isotropic``, Coulomb's friction through a floor contact in an elliptic
    cone."""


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
        """The learner keys of ``experiment`` (any :class:`LearnerSettings`, e.g. a ``config.Experiment``),
        copied by name; the settings no experiment sets at their defaults."""
        return cls(**{f.name: getattr(experiment, f.name) for f in dataclasses.fields(LearnerSettings)})
