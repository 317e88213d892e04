"""Experiment definitions: load a config file, resolve inheritance, validate, apply overrides.

A config (``config/paper.yaml``: the paper's experiments; ``config/extensions.yaml``: ours on top of it) has
``defaults`` (Table 2 and the modelling defaults; the learner keys have theirs in
``learn.settings.LearnerSettings``, which :class:`Experiment` inherits, through the training settings
``learn.settings.TrainingSettings``) and ``experiments``; an experiment lists the keys it changes and may
start from another (``inherit``).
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

from paper_repro.learn.settings import TrainingSettings

SCHEMA_PATH = Path(__file__).resolve().parent.parent / "config" / "schema.yaml"


class ConfigError(ValueError):
    """A config file that cannot be used; the message names the file and the key."""


@dataclass(frozen=True, kw_only=True)
class Experiment(TrainingSettings):
    """Everything one run needs: what its training loop reads (``learn.settings.TrainingSettings``, the
    learner keys and their defaults among it) and the run's own keys below (its validations, checkpoints
    and the network it keeps); every key without a default comes from the config file."""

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
        if isinstance(self.action_noise, tuple):
            out["action_noise"] = list(self.action_noise)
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
        if isinstance(values["action_noise"], list):
            values["action_noise"] = tuple(values["action_noise"])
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


def screened_config(config: dict, where: str = "config") -> dict:
    """``config`` on the default its screens ran on (``screening.default``, which changes ``defaults`` and
    ``experiments`` as a config file changes its base): where a screen's experiments resolve as they ran."""
    if "screening" not in config:
        raise ConfigError(f"{where}: no screening section (the screens and the default they ran on)")
    return deep_merge(config, config["screening"]["default"])


def load_experiment(
    path: str | Path, name: str, overrides: dict[str, Any] | None = None, screened: bool = False
) -> Experiment:
    """Load, resolve and override (``overrides`` are validated like the file's keys); ``screened``: resolve
    on the screens' default (:func:`screened_config`)."""
    config = load_config(path)
    experiment = resolve(screened_config(config, str(path)) if screened else config, name, str(path))
    if overrides:
        unknown = sorted(set(overrides) - {f.name for f in dataclasses.fields(Experiment)} - {"name"})
        if unknown:
            raise ConfigError(f"unknown override key(s) {', '.join(unknown)}")
        try:
            experiment = experiment.replace(**overrides)
        except ConfigError as exc:
            raise ConfigError(f"override: {exc}") from None
    return experiment
