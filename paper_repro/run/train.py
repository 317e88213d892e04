"""``python -m paper_repro train``: one experiment, one seed, into one run directory (the data contract).

Writes ``config.json``, ``episodes.csv``, ``updates.csv``, ``evals.csv``, ``train.log``, ``checkpoint/``
while running and, at the end, ``model_last.pt`` (the final network), ``model_best.pt`` (the network best
on the validation starts) and ``model.pt`` (a relative symlink naming one of them, per ``select_best``).
Running the same command again after the process died continues from the last checkpoint; a finished run
is left as it is.
"""

from __future__ import annotations

import collections
import csv
import dataclasses
import json
import logging
import os
import shutil
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from paper_repro import rules
from paper_repro.config import ConfigError, Experiment
from paper_repro.learn.dqn import DQNTraining
from paper_repro.learn.episodes import EPISODE_FIELDS
from paper_repro.learn.learner import UPDATE_STATS
from paper_repro.learn.networks import QFunction
from paper_repro.learn.policy import QPolicy, load_model, save_model
from paper_repro.learn.replay import remove_unlisted
from paper_repro.run.evaluate import VALIDATION_SEED, evaluate_policy, fixed_starts, summarize
from paper_repro.run.files import TRAIN_LOG
from paper_repro.scene.settings import SceneSettings

EPISODE_COLUMNS = ("episode", "stage", "epsilon", "psi", *EPISODE_FIELDS)
UPDATE_COLUMNS = ("update", "episode", *UPDATE_STATS)
EVAL_COLUMNS = ("episode", "stage", "whole_success", "whole_mean_steps", "stage_success", "stage_mean_steps")
# /2: replay chunk files beside state.pt; /3: the action gap; /4: demonstration flags, BCQ's behaviour net
CHECKPOINT_FORMAT = "paper_repro.checkpoint/4"


def resolve_device(device: str) -> str:
    """``auto``: CUDA when available, else the CPU."""
    if device == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    if device not in ("cpu", "cuda"):
        raise ValueError(f"device must be one of auto, cpu, cuda, got {device!r}")
    if device == "cuda" and not torch.cuda.is_available():
        raise ValueError("device cuda was asked for but torch sees no CUDA device")
    return device


class CsvLog:
    """An append-only CSV file whose size can be recorded in a checkpoint and restored on resume."""

    def __init__(self, path: Path, columns: tuple[str, ...]) -> None:
        self.path = path
        new = not path.exists() or path.stat().st_size == 0
        self._file = path.open("a", newline="")
        self._writer = csv.DictWriter(self._file, fieldnames=columns)
        if new:
            self._writer.writeheader()

    def write(self, row: dict) -> None:
        self._writer.writerow(row)

    def size(self) -> int:
        self._file.flush()
        return self._file.tell()

    def truncate(self, size: int) -> None:
        """Drop what was written after a checkpoint that recorded ``size`` bytes."""
        self._file.flush()
        if self._file.tell() < size:
            raise ConfigError(
                f"{self.path} is shorter than its checkpoint says ({self._file.tell()} < {size} bytes): "
                "it was removed or cut; delete the checkpoint to start the run from zero"
            )
        self._file.truncate(size)
        self._file.seek(size)

    def close(self) -> None:
        self._file.close()


def atomic_write(path: Path, write: Callable[[Path], object]) -> None:
    """``write(tmp)`` into ``path`` + ``.tmp``, then the one rename that replaces ``path``: a kill at any
    moment leaves the old file or the new one whole, never a part."""
    tmp = path.with_name(path.name + ".tmp")
    write(tmp)
    os.replace(tmp, path)


def atomic_symlink(path: Path, target: str) -> None:
    """``path`` becomes a symlink to ``target`` (relative to ``path``'s directory): a temporary symlink,
    then the one rename that replaces ``path`` (a stale temporary one of a killed process is replaced)."""

    def link(tmp: Path) -> None:
        tmp.unlink(missing_ok=True)
        tmp.symlink_to(target)

    atomic_write(path, link)


_NDARRAY = "__ndarray__"  # marks a numpy array stored as a tensor in state.pt


def _to_tensors(obj: Any) -> Any:
    """``obj`` with every numpy array as a marked tensor and every numpy scalar as a Python one, so that
    ``state.pt`` holds only what ``torch.load(weights_only=True)`` reads (no pickled code)."""
    if isinstance(obj, np.ndarray):
        return {_NDARRAY: torch.from_numpy(np.ascontiguousarray(obj))}
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, dict):
        return {k: _to_tensors(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return type(obj)(_to_tensors(v) for v in obj)
    return obj


def _from_tensors(obj: Any) -> Any:
    """Inverse of :func:`_to_tensors`."""
    if isinstance(obj, dict):
        if set(obj) == {_NDARRAY}:
            return obj[_NDARRAY].numpy()
        return {k: _from_tensors(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return type(obj)(_from_tensors(v) for v in obj)
    return obj


def stored_path(path: str | Path) -> str:
    """How a run stores a path it was given (``config.json``): relative to the working directory (the
    project root, where the workflow runs) when inside it, so a run directory moves with its project."""
    given = Path(path).absolute()  # a run's model.pt, a symlink, is stored as given, not as its target
    resolved = given.parent.resolve() / given.name if given.is_symlink() else given.resolve()
    cwd = Path.cwd().resolve()
    return str(resolved.relative_to(cwd)) if resolved.is_relative_to(cwd) else str(resolved)


def _logger(out: Path) -> logging.Logger:
    log = logging.getLogger(f"paper_repro.train.{out}")
    log.setLevel(logging.INFO)
    log.propagate = False
    if not log.handlers:
        handler = logging.FileHandler(out / TRAIN_LOG)
        handler.setFormatter(logging.Formatter("%(asctime)s %(message)s"))
        log.addHandler(handler)
    return log


class _Evaluator:
    """Periodic greedy evaluations during training on fixed validation starts (never the test starts)."""

    def __init__(self, experiment: Experiment, nthread: int | None) -> None:
        self.experiment = experiment
        self.scene = SceneSettings.of(experiment).replace(  # validation episodes end at eval_max_steps
            max_steps=min(experiment.eval_max_steps or experiment.max_steps, experiment.max_steps)
        )
        self.nthread = nthread
        self._starts: dict[int, tuple] = {}

    def starts(self, stage: int) -> tuple:
        e = self.experiment
        if stage not in self._starts:
            self._starts[stage] = fixed_starts(
                e.num_robots, e.eval_episodes, stage, e.num_stages, VALIDATION_SEED + stage
            )
        return self._starts[stage]

    def __call__(self, training: DQNTraining) -> dict:
        e = self.experiment
        policy = QPolicy(
            training.acting_networks, e.num_robots, e.frames, e.eval_epsilon, VALIDATION_SEED,
            training.device, state=e.state, start_frames=e.start_frames,
        )  # fmt: skip
        stage = training.current_stage

        def success_and_steps(region: int) -> dict:
            rows = evaluate_policy(
                policy, self.scene, self.starts(region), seed=VALIDATION_SEED, nthread=self.nthread
            )
            return summarize(rows)

        whole = success_and_steps(e.num_stages)
        here = whole if stage == e.num_stages else success_and_steps(stage)
        return {
            "episode": training.finished,
            "stage": stage,
            "whole_success": whole["success_rate"],
            "whole_mean_steps": whole["mean_steps_all"],
            "stage_success": here["success_rate"],
            "stage_mean_steps": here["mean_steps_all"],
        }


def load_q_single(run: str | Path, experiment: Experiment) -> tuple[QFunction, int]:
    """The pretrained Q_single of a single-robot run, for policy reuse (Algorithm 2, line 4): its network
    and frame count; a clear error if it is missing or does not fit ``experiment``."""
    try:
        nets, stored = load_model(run)
    except (FileNotFoundError, ValueError) as exc:
        raise ValueError(f"--reuse-from {run}: {exc}") from None
    single = stored["experiment"]
    if single["num_robots"] != 1 or len(nets) != 1:
        raise ValueError(
            f"--reuse-from {run}: a {single['num_robots']}-robot model; Q_single is a single-robot run's"
        )
    if single["control_period"] != experiment.control_period:
        raise ValueError(
            f"--reuse-from {run}: Q_single was trained at control_period {single['control_period']} s, "
            f"this experiment steps at {experiment.control_period} s"
        )
    # Q_single reads each robot's own frames of Q_multi's stack: the start of each (the parts of its
    # state), after the same start of an episode
    for key, fits in (
        ("state", rules.reads_prefix(single["state"], experiment.state)),
        ("start_frames", single["start_frames"] == experiment.start_frames),
    ):
        if not fits:
            raise ValueError(
                f"--reuse-from {run}: Q_single was trained with {key} {single[key]!r}, this experiment "
                f"{experiment.name} has {key} {getattr(experiment, key)!r}"
            )
    return nets[0], single["frames"]


def _crossed(before: int, after: int, every: int) -> bool:
    return before // every < after // every


@dataclass
class OpenRun:
    """A run opened by :func:`open_run`: where it lives, what it trains, and where its logs stand."""

    out: Path
    experiment: Experiment
    seed: int
    config: dict
    """``config.json``'s identity of the run (experiment, seed, reuse_from): a checkpoint must match it."""
    training: DQNTraining
    logs: dict[str, CsvLog]
    best: dict
    """The periodic evaluation that model_best.pt comes from (episode, whole_success, ...)."""
    log: logging.Logger

    @property
    def checkpoint_path(self) -> Path:
        return checkpoint_path(self.out)


def checkpoint_path(out: Path) -> Path:
    """``state.pt`` of a run directory's checkpoint (the replay chunks lie beside it)."""
    return out / "checkpoint" / "state.pt"


def _q_single_for(experiment: Experiment, reuse_from: str | Path | None) -> tuple[QFunction, int] | None:
    """Algorithm 2, line 4: the Q_single of ``reuse_from`` when the experiment reuses a policy; an error
    when one is missing or given without need."""
    if experiment.policy_reuse:
        if reuse_from is None:
            raise ValueError(
                f"experiment {experiment.name} reuses a single-robot policy: give --reuse-from RUN_DIR"
            )
        return load_q_single(reuse_from, experiment)
    if reuse_from is not None:
        raise ValueError(f"experiment {experiment.name} does not use policy reuse; drop --reuse-from")
    return None


def _is_finished(out: Path, config: dict, log: logging.Logger) -> bool:
    """Whether ``out`` holds the finished run of ``config`` (its model.pt); a finished run of another
    config is an error."""
    if not (out / "model.pt").exists():
        return False
    stored = json.loads((out / "config.json").read_text()) if (out / "config.json").exists() else None
    if stored is None or {k: stored.get(k) for k in config} != config:
        raise ConfigError(f"{out} holds a finished run of another config; choose another --out or delete it")
    log.info("run already complete: nothing to do")
    return True


def _start_logs(out: Path, config: dict, device: str, log: logging.Logger) -> None:
    """A new run: no logs of an earlier attempt, ``config.json`` (the run's identity, device, torch)."""
    for name in ("episodes.csv", "updates.csv", "evals.csv"):
        (out / name).unlink(missing_ok=True)
    (out / "config.json").write_text(
        json.dumps({**config, "device": device, "torch": torch.__version__}, indent=2) + "\n"
    )
    experiment = config["experiment"]
    log.info("start %s seed %d on %s: %s", experiment["name"], config["seed"], device, json.dumps(experiment))


def _resume(run: OpenRun, state: dict) -> None:
    """The run of a checkpoint: the training state, the replay chunks it lists, the best validation so
    far, and the logs cut back to the sizes it recorded."""
    directory = run.checkpoint_path.parent
    try:
        run.training.load_state_dict(state["training"], directory)
    except ValueError as exc:
        raise ConfigError(
            f"checkpoint {directory} is damaged ({exc}); delete it to start from zero"
        ) from None
    remove_unlisted(directory, state["training"]["replays"])
    run.best = state["best"]
    for name, size in state["csv_sizes"].items():
        run.logs[name].truncate(size)
    run.log.info(
        "resume %s seed %d at episode %d from %s", run.experiment.name, run.seed, run.training.finished,
        run.checkpoint_path,
    )  # fmt: skip


def open_run(
    experiment: Experiment, seed: int, out_dir: str | Path, device: str = "auto", nthread: int | None = None,
    reuse_from: str | Path | None = None,
) -> OpenRun | None:  # fmt: skip
    """Open a run directory: a new run (``config.json``, Algorithm 1 / 2 lines 1-4), or the one its
    checkpoint holds (the logs cut back to it); ``None`` when the run is already finished."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    device = resolve_device(device)
    log = _logger(out)
    q_single = _q_single_for(experiment, reuse_from)
    reuse = None if reuse_from is None else stored_path(reuse_from)
    config = {"experiment": experiment.to_dict(), "seed": seed, "reuse_from": reuse}
    if _is_finished(out, config, log):
        return None
    training = DQNTraining(experiment, seed, device=device, nthread=nthread, q_single=q_single)
    checkpoint = checkpoint_path(out)
    state = _load_checkpoint(checkpoint, config) if checkpoint.exists() else None
    if state is None:
        _start_logs(out, config, device, log)
    logs = {
        "episodes": CsvLog(out / "episodes.csv", EPISODE_COLUMNS),
        "updates": CsvLog(out / "updates.csv", UPDATE_COLUMNS),
        "evals": CsvLog(out / "evals.csv", EVAL_COLUMNS),
    }
    run = OpenRun(out, experiment, seed, config, training, logs, {"episode": -1, "whole_success": -1.0}, log)
    if state is not None:
        _resume(run, state)
    return run


class RunHooks:
    """What happens around Algorithm 1 / 2 after each control step at which episodes ended
    (``DQNTraining.run``, ``learn.dqn.LoopHooks``): the rows of episodes.csv and updates.csv, the progress
    bar, the periodic validation (evals.csv, model_best.pt) and the checkpoints."""

    def __init__(self, run: OpenRun, quiet: bool, nthread: int | None) -> None:
        self.run, self.evaluator = run, _Evaluator(run.experiment, nthread)
        self.recent: collections.deque[int] = collections.deque(maxlen=100)
        self.bar = tqdm(
            total=run.experiment.episodes, initial=run.training.finished, unit="ep",
            disable=quiet or not sys.stderr.isatty(), desc=f"{run.experiment.name} seed {run.seed}",
        )  # fmt: skip

    def episodes_ended(
        self, training: DQNTraining, episodes: list[dict], updates: list[dict], finished_before: int
    ) -> None:
        run, e = self.run, self.run.experiment
        for episode in episodes:
            run.logs["episodes"].write(episode)
            self.recent.append(episode["success"])
        for update in updates:
            run.logs["updates"].write(update)
        self.bar.update(training.finished - finished_before)
        self.bar.set_postfix(
            stage=training.current_stage, eps=f"{episodes[-1]['epsilon']:.2f}",
            success100=f"{sum(self.recent) / len(self.recent):.2f}",
        )  # fmt: skip
        if _crossed(finished_before, training.finished, e.eval_every) or training.done:
            with training.timers.timed("evaluation"):
                self._validate(training)
        if _crossed(finished_before, training.finished, e.checkpoint_every) and not training.done:
            with training.timers.timed("checkpoints"):
                training.timers.update_total()
                _save_checkpoint(run.checkpoint_path, run.config, training, run.logs, run.best)
            run.log.info("checkpoint at episode %d", training.finished)

    def _validate(self, training: DQNTraining) -> None:
        """One periodic evaluation into evals.csv; model_best.pt when it is the best so far (the latest
        among equals)."""
        run = self.run
        evaluation = self.evaluator(training)
        run.logs["evals"].write(evaluation)
        if evaluation["whole_success"] >= run.best["whole_success"]:
            run.best.update(evaluation)
            _save_model(run.out / "model_best.pt", training, run.experiment, run.seed)

    def close(self) -> None:
        self.bar.close()
        for csv_log in self.run.logs.values():
            csv_log.close()


def finish_run(run: OpenRun, keep_checkpoint: bool = False) -> None:
    """The end of a run: model_last.pt (the final network), timing.json, then model.pt (a relative symlink
    to model_last.pt or model_best.pt, per select_best; written last, it marks the run finished); the
    checkpoint goes after it unless ``keep_checkpoint``."""
    training, experiment, out, log = run.training, run.experiment, run.out, run.log
    _save_model(out / "model_last.pt", training, experiment, run.seed)
    chosen = "model_best.pt" if experiment.select_best else "model_last.pt"
    log.info(
        "model.pt = %s; model_best.pt: the network of episode %d (validation success %.2f)",
        chosen, run.best["episode"], run.best["whole_success"],
    )  # fmt: skip
    timers = training.timers
    timers.update_total()
    other = timers.total - timers.simulation - timers.updates
    log.info(
        "done: %d episodes, %d gradient steps; wall time %.1f s = simulation %.1f s (%.0f%%) "
        "+ gradient updates %.1f s (%.0f%%) + everything else %.1f s (%.0f%%; "
        "of which evaluations %.1f s, checkpoints %.1f s)",
        training.finished, training.updates, timers.total,
        timers.simulation, 100 * timers.simulation / timers.total,
        timers.updates, 100 * timers.updates / timers.total,
        other, 100 * other / timers.total, timers.evaluation, timers.checkpoints,
    )  # fmt: skip
    (out / "timing.json").write_text(
        json.dumps({**dataclasses.asdict(timers), "other": other}, indent=2) + "\n"
    )
    atomic_symlink(out / "model.pt", chosen)
    if not keep_checkpoint:
        shutil.rmtree(run.checkpoint_path.parent, ignore_errors=True)


def train(
    experiment: Experiment,
    seed: int,
    out_dir: str | Path,
    device: str = "auto",
    quiet: bool = False,
    nthread: int | None = None,
    reuse_from: str | Path | None = None,
    keep_checkpoint: bool = False,
) -> Path:
    """Train (or resume, or leave a finished run alone) and return the run directory: open the run,
    run Algorithm 1 / 2 with the hooks around it, finish the run. A finished run deletes its checkpoint
    (the replay memory: hundreds of MB) unless ``keep_checkpoint``.

    ``nthread``: threads of the simulator's rollouts (default: all cores). Torch runs on one thread: for
    these small networks a second one gains at most 15% and collapses when the cores are busy (see
    ``bench learn``), and one thread makes the weights independent of the machine's core count.
    """
    torch.set_num_threads(1)
    run = open_run(experiment, seed, out_dir, device, nthread, reuse_from)
    if run is None:
        return Path(out_dir)
    hooks = RunHooks(run, quiet, nthread)
    try:
        run.training.run(hooks)
    finally:
        hooks.close()
    finish_run(run, keep_checkpoint)
    return run.out


def _save_model(path: Path, training: DQNTraining, experiment: Experiment, seed: int) -> None:
    atomic_write(path, lambda tmp: save_model(tmp, training.acting_networks, experiment.to_dict(), seed))


def _save_checkpoint(path: Path, config: dict, training: DQNTraining, logs: dict, best: dict) -> None:
    """``state.pt`` plus the replay chunks changed since the last checkpoint; replacing ``state.pt`` is
    the commit, so a kill at any point leaves the previous checkpoint whole."""
    path.parent.mkdir(parents=True, exist_ok=True)
    state = {
        "format": CHECKPOINT_FORMAT,
        "config": config,
        "training": _to_tensors(training.state_dict(path.parent)),
        "csv_sizes": {name: csv_log.size() for name, csv_log in logs.items()},
        "best": dict(best),
    }
    atomic_write(path, lambda tmp: torch.save(state, tmp))
    remove_unlisted(path.parent, state["training"]["replays"])


def _load_checkpoint(path: Path, config: dict) -> dict:
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # a truncated or foreign file: never silently start from zero
        raise ConfigError(
            f"checkpoint {path} is corrupt ({exc}); delete it to start the run from zero"
        ) from None
    if not isinstance(state, dict) or state.get("format") != CHECKPOINT_FORMAT:
        raise ConfigError(f"{path} is not a paper_repro checkpoint; delete it to start the run from zero")
    state["training"] = _from_tensors(state["training"])
    if state["config"] != config:
        old, new = state["config"]["experiment"], config["experiment"]
        keys = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
        if state["config"]["seed"] != config["seed"]:
            keys.append("seed")
        raise ConfigError(
            f"checkpoint {path} was written for another config (differs in: {', '.join(keys)}); "
            "use another --out or delete the checkpoint to start from zero"
        )
    return state
