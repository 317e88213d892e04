"""Experiment definitions: load a config file, resolve inheritance, validate, apply overrides.

A config (``config/paper.yaml``: the paper's experiments; ``config/extensions.yaml``: ours on top of it) has
``defaults`` (Table 2 and the modelling defaults; the learner keys have theirs in
``learn.settings.LearnerSettings``, which :class:`Experiment` inherits) and ``experiments``; an
experiment lists the keys it changes and may start from another (``inherit``).
``overrides`` change keys of every experiment (``config/smoke.yaml``); ``workflow`` holds what the
Snakefile needs (seeds, evaluation sizes); ``base`` names a file to start from.
``config/schema.yaml`` is the one schema: the workflow validates against it too.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jsonschema
import yaml

from paper_repro.learn.settings import LearnerSettings

SCHEMA_PATH = Path(__file__).resolve().parent.parent / "config" / "schema.yaml"


class ConfigError(ValueError):
    """A config file that cannot be used; the message names the file and the key."""


@dataclass(frozen=True, kw_only=True)
class Experiment(LearnerSettings):
    """Everything one training run needs (Table 2 plus what the paper leaves open). The learner keys and
    their defaults are :class:`~paper_repro.learn.settings.LearnerSettings`'s; every other key comes from
    the config file."""

    name: str
    """Experiment name, a row of Tables 3-4 (e.g. ``single_region``)."""
    num_robots: int
    """Robots pushing the pallet: 1 (Sec. 7.2) or 2 (Sec. 7.3)."""
    pallet_mass: float
    """Pallet mass as the paper gives it, in kg: 0.1 (light, one robot) or 0.3 (heavy, two). It names one
    of the two simulated pallets, ``scene.pallet.PALLETS`` (the heavy one weighs 60 kg; docs/modelling.md,
    "Modelling decisions")."""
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
    hand-written, 2.5-3x faster) or ``reference`` (``learn.reference_update.ReferenceLearner``: autograd and
    ``torch.optim.Adam``, where every variant lands first); tested equal."""
    replay_warmup: int
    """Transitions stored before the first gradient step (0: learn from the first episode)."""
    action_noise: float
    """Eq. 8 sigma on v and w during training (0 in the paper)."""
    wall_penalty: str
    """How a wall contact enters eq. 7: ``replace`` (as printed) or ``add`` (``rules.WALL_PENALTY_MODES``)."""
    wall_penalty_scale: float
    """The factor on eq. 7's two wall penalties, -0.01 (pallet) and -0.005 (robot): 1 as printed; beyond
    the paper, more widens the gap between a pinned robot's way out and pressing on."""
    state: str
    """What each robot's frame holds (``rules.frame``): ``paper``, eq. 5's 6 numbers; beyond the paper,
    ``last_action``: and the robot's previous action one-hot (6; zeros in an episode's first frame, as R2D2
    feeds it), ``walls``: and its distances to the four walls ahead, left, behind and right along its own
    axes (4, clipped at 3.5 m, the LDS range), ``last_action_walls``: both."""
    start_frames: str
    """The older frames of a new episode's frame stack: ``repeat`` its first frame, or ``zeros`` (beyond the
    paper: "just started" then differs from "stuck")."""
    floor_friction: str
    """How the floor holds the pallet (``scene/pallet.py``): ``axes``, MuJoCo's friction on each planar
    joint (the runs before issue 25; a square, not a circle: two robots cannot push the heavy pallet along a
    world diagonal), or ``isotropic``, Coulomb's friction through a floor contact in an elliptic cone."""
    eval_every: int
    """Finished episodes between greedy evaluations logged to ``evals.csv``."""
    eval_episodes: int
    """Fixed starts in each evaluation set during training (whole arena, current stage)."""
    eval_max_steps: int | None
    """Control steps after which a validation episode during training counts as failed (``None``, or
    more than T: T).
    Fewer than T keep the validations cheap; the test evaluations (Tables 3-5) always run T steps."""
    eval_epsilon: float
    """Epsilon of evaluation episodes (0: greedy)."""
    checkpoint_every: int
    """Finished episodes between checkpoints."""
    select_best: bool
    """``model.pt`` is the network that scored best on the whole-arena validation starts of the periodic
    evaluations (latest among equals), otherwise the final network; both are kept, as ``model_best.pt``
    and ``model_last.pt``."""

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON view (the form stored in ``config.json`` and ``model.pt``)."""
        out = dataclasses.asdict(self)
        out["hidden"] = list(self.hidden)
        return out

    @classmethod
    def from_dict(cls, values: dict[str, Any], where: str | None = None) -> Experiment:
        """Inverse of :meth:`to_dict` (a stored run: ``config.json``, ``model.pt``), validated against the
        schema. Every key must be there: a stored run is never completed with today's defaults.
        ``where`` names the source in an error (default: the experiment)."""
        where = where or f"experiment {values.get('name')!r}"
        missing = sorted({f.name for f in dataclasses.fields(cls)} - set(values))
        if missing:
            raise ConfigError(f"{where}: missing key(s) {', '.join(missing)}")
        return cls._from_keys(values, where)

    @classmethod
    def _from_keys(cls, values: dict[str, Any], where: str) -> Experiment:
        """The experiment of ``values`` (``name`` and keys), validated; a key it lacks that has a default
        (a learner key: :class:`LearnerSettings`) takes it, one without is an error naming it."""
        values = dict(values)
        name = values.pop("name")
        _validate(values, _schema()["$defs"]["experiment"], where)
        return cls(name=name, **{**values, "hidden": tuple(values["hidden"])})

    def replace(self, **changes: Any) -> Experiment:
        """A copy with ``changes`` applied and validated (the CLI's overrides)."""
        values = {**self.to_dict(), **changes}
        return Experiment.from_dict(values)


@functools.cache
def _schema() -> dict:
    """config/schema.yaml, with every field of :class:`Experiment` that has no default (every key but the
    learner keys) required of a resolved experiment; read once (callers do not change it)."""
    with SCHEMA_PATH.open() as f:
        schema = yaml.safe_load(f)
    schema["$defs"]["experiment"]["required"] = [
        f.name
        for f in dataclasses.fields(Experiment)
        if f.name != "name" and f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
    ]
    return schema


def _validate(instance: Any, schema: dict, where: str) -> None:
    root = _schema()
    resolver_schema = {**schema, "$defs": root["$defs"]}
    validator = jsonschema.Draft202012Validator(resolver_schema)
    errors = sorted(validator.iter_errors(instance), key=lambda e: list(e.absolute_path))
    if errors:
        error = errors[0]
        key = ".".join(str(p) for p in error.absolute_path) or "(top level)"
        if error.validator == "required":
            missing = sorted(set(error.validator_value) - set(error.instance))
            raise ConfigError(f"{where}: missing key(s) {', '.join(missing)}")
        if error.validator == "additionalProperties":
            raise ConfigError(f"{where}: {key}: {error.message}")
        raise ConfigError(f"{where}: key {key}: {error.message}")


def deep_merge(base: dict, changes: dict) -> dict:
    """``base`` with ``changes`` applied key by key, recursing into mappings (Snakemake's ``--configfile``
    merge, so the workflow and the CLI see the same config)."""
    out = dict(base)
    for key, value in changes.items():
        out[key] = (
            deep_merge(out[key], value)
            if isinstance(value, dict) and isinstance(out.get(key), dict)
            else value
        )
    return out


def _read(path: Path) -> dict:
    try:
        with path.open() as f:
            config = yaml.safe_load(f)
    except FileNotFoundError:
        raise ConfigError(f"config file {path} does not exist") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"config file {path} is not valid YAML: {exc}") from None
    if not isinstance(config, dict):
        raise ConfigError(f"config file {path} must hold a mapping, got {type(config).__name__}")
    return with_base(config, path.parent)


def with_base(config: dict, directory: str | Path) -> dict:
    """``config`` on top of the file its ``base`` names (in ``directory``, its own base resolved in turn);
    a config without ``base`` as it is. The workflow applies it to Snakemake's merged config."""
    if "base" not in config:
        return config
    rest = {k: v for k, v in config.items() if k != "base"}
    return deep_merge(_read(Path(directory) / config["base"]), rest)


def load_config(path: str | Path) -> dict:
    """Read and validate a config file (``defaults`` + ``experiments`` [+ ``overrides``, ``workflow``]),
    after merging the file it names as ``base``."""
    path = Path(path)
    config = _read(path)
    validate_config(config, str(path))
    return config


def validate_config(config: dict, where: str = "config") -> None:
    """Check a whole config against ``config/schema.yaml`` (the workflow calls this too)."""
    _validate(config, _schema(), where)


def experiment_names(config: dict) -> list[str]:
    return list(config["experiments"])


def resolve(config: dict, name: str, where: str = "config") -> Experiment:
    """The experiment ``name``: defaults, then each ``inherit`` ancestor, then its own keys (a learner key
    none of them sets: its :class:`LearnerSettings` default)."""
    experiments = config["experiments"]
    if name not in experiments:
        raise ConfigError(f"{where}: unknown experiment {name!r}; valid names: {', '.join(experiments)}")
    chain: list[str] = []
    current: str | None = name
    while current is not None:
        if current in chain:
            raise ConfigError(f"{where}: experiments.{name}: inherit cycle {' -> '.join([*chain, current])}")
        if current not in experiments:
            raise ConfigError(
                f"{where}: experiments.{chain[-1]}.inherit: unknown experiment {current!r}; "
                f"valid names: {', '.join(experiments)}"
            )
        chain.append(current)
        current = experiments[current].get("inherit")
    values: dict[str, Any] = dict(config.get("defaults") or {})
    for ancestor in reversed(chain):
        values.update({k: v for k, v in experiments[ancestor].items() if k != "inherit"})
    values.update(config.get("overrides") or {})  # e.g. the smoke config's reduced episodes
    return Experiment._from_keys({"name": name, **values}, f"{where}: experiments.{name}")


def load_experiment(path: str | Path, name: str, overrides: dict[str, Any] | None = None) -> Experiment:
    """Load, resolve and override (``overrides`` are validated like the file's keys)."""
    experiment = resolve(load_config(path), name, str(path))
    if overrides:
        unknown = sorted(set(overrides) - {f.name for f in dataclasses.fields(Experiment)} - {"name"})
        if unknown:
            raise ConfigError(f"unknown override key(s) {', '.join(unknown)}")
        try:
            experiment = experiment.replace(**overrides)
        except ConfigError as exc:
            raise ConfigError(f"override: {exc}") from None
    return experiment
