"""``python -m paper_repro store RUN_DIR DEST_DIR``: a finished run in the form ``data/reference`` keeps.

The stored form holds the run's files (no checkpoint) with
- each per-episode table (``episodes.csv``, ``updates.csv``, an evaluation's per-episode CSV beside its
  JSON summary) xz-compressed as ``NAME.csv.xz`` (LZMA at preset 9: a quarter smaller than gzip at level
  9 on these tables; no time stamp, so storing twice gives the same bytes; ``run.files.run_file`` finds
  either form; ``evals.csv``, the small validation log, stays as it is);
- each network once: ``model.pt`` a relative symlink to the file it equals (``model_last.pt`` or
  ``model_best.pt``, as ``train`` writes it), and ``model_best.pt`` one to ``model_last.pt`` where the best
  validated network is the final one; files are compared by their loaded contents, not their bytes.
- ``train.log`` with the run directory's absolute path, where a resume names its checkpoint by it (a
  run trained with an absolute ``--out``), written ``<run>``: nothing stored names the machine it ran on;
- a residual Q_multi's frozen Q_single once: where its weights equal the online network of the model file
  the run reused (``reuse_from``, or ``prior_from``), the stored model names that file relative to itself
  (``prior_from``, with the weights' sha256) instead of holding them again, and ``load_model`` reads them
  back from it (a residual model file is 92% its prior's weights).

``evaluations`` (the workflow's ``data/eval``) adds the run's evaluations
``{evaluations}/{experiment}/seed{seed}_{policy}.json`` / ``.csv`` as ``eval_{policy}.json`` /
``eval_{policy}.csv.xz``, and its analyses ``seed{seed}_{anatomy,cooperation}_noise0.json`` as
``{anatomy,cooperation}_noise0.json``: the names the committed runs give them (and the workflow's
reference mode reads).
"""

from __future__ import annotations

import io
import json
import lzma
import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch

from paper_repro.learn import policy
from paper_repro.run.files import COMPRESSED, TRAIN_LOG

PER_EPISODE_TABLES = ("episodes.csv", "updates.csv")
MODEL, LAST, BEST = "model.pt", "model_last.pt", "model_best.pt"
NETWORKS = (MODEL, LAST, BEST)


@dataclass(frozen=True)
class Link:
    """A stored symlink: the sibling file it names."""

    target: str


Stored = bytes | Link
"""What a stored file holds: its bytes (compressed for a ``.csv.xz``), or the sibling it links to."""


RUN_NAMED = "<run>"  # how the stored train.log names the run's own directory, wherever it was trained
ANALYSES = ("anatomy_", "cooperation_")  # the analyses of its greedy test episodes (paper_repro.analysis)


def is_per_episode_table(path: Path) -> bool:
    """Whether ``path`` is a per-episode table: ``episodes.csv``, ``updates.csv``, or an evaluation's
    per-episode CSV (a ``.csv`` beside the ``.json`` summary of the same name)."""
    return path.suffix == ".csv" and (path.name in PER_EPISODE_TABLES or path.with_suffix(".json").exists())


def compress(data: bytes) -> bytes:
    """xz (LZMA at preset 9), which stores no time stamp or name: the same bytes for the same data."""
    return lzma.compress(data, preset=9)


def decompress(data: bytes) -> bytes:
    """The table a stored ``.csv.xz`` holds."""
    return lzma.decompress(data)


def _equal(a: Any, b: Any) -> bool:
    """Whether two loaded model files hold the same: tensors equal in dtype, shape and values, the rest
    equal as plain data."""
    if isinstance(a, torch.Tensor) or isinstance(b, torch.Tensor):
        return (
            isinstance(a, torch.Tensor) and isinstance(b, torch.Tensor)
            and a.dtype == b.dtype and a.shape == b.shape and torch.equal(a, b)
        )  # fmt: skip
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return type(a) is type(b) and len(a) == len(b) and all(map(_equal, a, b))
    return type(a) is type(b) and a == b


def same_network(a: Path, b: Path) -> bool:
    """Whether two model files hold the same network and experiment (their bytes, or else their loaded
    contents: a file saved again under another name differs in bytes only)."""
    if a.read_bytes() == b.read_bytes():
        return True
    load = [torch.load(path, map_location="cpu", weights_only=True) for path in (a, b)]
    return _equal(*load)


def _sibling_link(path: Path) -> Link | None:
    """A symlink to a file beside it, as stored; ``None`` for anything else."""
    if not path.is_symlink():
        return None
    target = os.readlink(path)
    return Link(target) if "/" not in target and (path.parent / target).is_file() else None


def _network_links(run: Path) -> dict[str, Link]:
    """The model files of ``run`` that hold the same network as a sibling, each with the sibling it
    links to: model_best.pt -> model_last.pt, and model.pt -> the one ``train`` chose (``select_best``),
    else the other, where equal. A model.pt that equals neither stays a file."""
    links = {}
    last, best = run / LAST, run / BEST
    if last.is_file() and best.is_file() and not best.is_symlink() and same_network(best, last):
        links[BEST] = Link(LAST)
    model = run / MODEL
    if model.is_file() and not model.is_symlink():
        config = run / "config.json"
        select_best = config.exists() and json.loads(config.read_text())["experiment"].get("select_best")
        for name in (BEST, LAST) if select_best else (LAST, BEST):
            if (run / name).is_file() and same_network(model, run / name):
                links[MODEL] = Link(name)
                break
    return links


@dataclass(frozen=True)
class PriorSource:
    """Where a stored residual model finds its frozen Q_single: ``model``, a Q_single's model file, named
    relative to the stored model's directory as ``reference``, its ``weights`` under the prior's names;
    ``required``: a residual model whose prior is another Q_single is an error (else it is stored whole)."""

    model: Path
    reference: str
    weights: dict[str, torch.Tensor] = field(compare=False, repr=False)
    required: bool

    @classmethod
    def of(cls, q_single_run: str | Path, dest: str | Path, required: bool) -> PriorSource:
        """The model file of the Q_single run (or model file) ``q_single_run``, seen from ``dest``, read
        once for every model file stored."""
        model = policy.model_path(q_single_run)
        reference = os.path.relpath(model.absolute(), Path(dest).absolute())
        return cls(model, reference, policy.prior_weights(model), required)


def _without_prior(path: Path, prior: PriorSource) -> bytes | None:
    """The model file ``path`` with its frozen Q_single's weights replaced by ``prior``'s name (and their
    digest), where ``path`` is a residual model whose prior equals ``prior``'s Q_single; ``None`` else."""
    stored = policy.read_model_file(path)
    if "prior" not in stored:
        return None
    weights = prior.weights
    for net in stored["networks"]:
        held = {k: v for k, v in net.items() if k.startswith(policy.PRIOR_WEIGHTS)}
        if not _equal(held, weights):
            if prior.required:
                raise ValueError(f"{path}: its frozen Q_single is not the one of {prior.model} (prior_from)")
            return None
    networks = [{k: v for k, v in net.items() if k not in weights} for net in stored["networks"]]
    digest = policy.weights_digest(weights)
    slim = {**stored, "networks": networks, policy.PRIOR_FROM: prior.reference, policy.PRIOR_DIGEST: digest}
    buffer = io.BytesIO()
    torch.save(slim, buffer)  # the same bytes for the same contents
    return buffer.getvalue()


def stored_form(directory: Path, prior: PriorSource | None = None) -> dict[str, Stored]:
    """The files of ``directory`` as stored (its regular files and sibling symlinks; no subdirectory, no
    ``.tmp`` left by a killed write): per-episode tables compressed, each network once, a residual model's
    frozen Q_single named by ``prior`` where it is that one, the run's own absolute path in its log
    ``<run>``."""
    directory = Path(directory)
    links = _network_links(directory)
    form: dict[str, Stored] = {}
    for path in sorted(directory.iterdir()):
        if path.is_dir() or path.suffix == ".tmp":
            continue
        link = links.get(path.name) or _sibling_link(path)
        slim = _without_prior(path, prior) if link is None and prior and path.name in NETWORKS else None
        if link is not None:
            form[path.name] = link
        elif slim is not None:
            form[path.name] = slim
        elif is_per_episode_table(path):
            form[path.name + COMPRESSED] = compress(path.read_bytes())
        elif path.name.endswith(".csv" + COMPRESSED):
            form[path.name] = compress(decompress(path.read_bytes()))
        elif path.name == TRAIN_LOG:  # a resume names the checkpoint by the path the run was given
            form[path.name] = path.read_bytes().replace(os.fsencode(directory.resolve()), RUN_NAMED.encode())
        else:
            form[path.name] = path.read_bytes()
    return form


def _evaluations_of(run: Path, evaluations: Path) -> dict[str, Stored]:
    """The run's evaluations in the workflow's ``evaluations`` directory, under their stored names."""
    config = json.loads((run / "config.json").read_text())
    experiment, seed = config["experiment"]["name"], config["seed"]
    prefix = f"seed{seed}_"
    found: dict[str, Stored] = {}
    for path in sorted((evaluations / experiment).glob(f"{prefix}*")):
        if path.suffix not in (".json", ".csv"):
            continue
        stem = path.name.removeprefix(prefix)
        name = stem if stem.startswith(ANALYSES) else "eval_" + stem
        if path.suffix == ".csv":
            found[name + COMPRESSED] = compress(path.read_bytes())
        else:
            found[name] = path.read_bytes()
    if not any(name.endswith(".json") for name in found):
        raise FileNotFoundError(f"{evaluations / experiment} holds no evaluation {prefix}*.json of {run}")
    return found


def _finished_run(run: Path) -> None:
    """A clear error when ``run`` is not a finished training run."""
    if not run.is_dir():
        raise FileNotFoundError(f"{run} is not a run directory")
    if not (run / "config.json").is_file():
        raise ValueError(f"{run} is not a run directory (no config.json)")
    if not (run / MODEL).is_file():
        raise ValueError(f"{run} is not a finished run (no {MODEL}: its training has not ended)")


def _same_file(name: str, stored: Stored, path: Path) -> bool:
    """Whether ``path`` holds what ``stored`` says (a compressed table: the same data)."""
    if isinstance(stored, Link):
        return path.is_symlink() and os.readlink(path) == stored.target
    if path.is_symlink() or not path.is_file():
        return False
    if name.endswith(COMPRESSED):
        return decompress(path.read_bytes()) == decompress(stored)
    return path.read_bytes() == stored


def differences(form: dict[str, Stored], directory: Path) -> list[str]:
    """The files in which ``directory`` differs from ``form`` (missing, extra or other contents)."""
    present = {path.name for path in directory.iterdir() if not path.is_dir()}
    return sorted(
        {name for name in form if name not in present or not _same_file(name, form[name], directory / name)}
        | (present - set(form))
    )


def write_form(form: dict[str, Stored], directory: Path) -> None:
    """Write ``form`` into the new directory ``directory``."""
    directory.mkdir(parents=True)
    for name, stored in form.items():
        if isinstance(stored, Link):
            (directory / name).symlink_to(stored.target)
        else:
            (directory / name).write_bytes(stored)


def named_priors(directory: str | Path) -> dict[str, str]:
    """The stored model files of ``directory`` that name their frozen Q_single's model file, with it."""
    found = {}
    for name in NETWORKS:
        path = Path(directory) / name
        if path.is_file() and not path.is_symlink():
            reference = policy.read_model_file(path).get(policy.PRIOR_FROM)
            if reference is not None:
                found[name] = reference
    return found


def _prior_source(run: Path, dest: Path, prior_from: str | Path | None) -> PriorSource | None:
    """Where the stored models of ``run`` find their frozen Q_single: ``prior_from``, else the run's
    ``reuse_from`` where that is still there; ``None`` for a run without policy reuse."""
    if prior_from is not None:
        return PriorSource.of(prior_from, dest, required=True)
    reuse_from = json.loads((run / "config.json").read_text()).get("reuse_from")
    if reuse_from is None or not (Path(reuse_from) / MODEL).is_file():
        return None
    return PriorSource.of(reuse_from, dest, required=False)


def store_run(
    run: str | Path,
    dest: str | Path,
    evaluations: str | Path | None = None,
    prior_from: str | Path | None = None,
) -> bool:
    """Store the finished run ``run`` (and its evaluations in ``evaluations``) into ``dest`` in the stored
    form, a residual model naming the Q_single of ``prior_from`` (default: the run's ``reuse_from``) where
    its prior is that one; ``False`` where ``dest`` already holds exactly that, an error naming the files
    where it holds something else. ``dest`` is written whole or not at all (a temporary directory, then
    one rename)."""
    run, dest = Path(run), Path(dest)
    _finished_run(run)
    form = stored_form(run, _prior_source(run, dest, prior_from))
    if evaluations is not None:
        for name, stored in _evaluations_of(run, Path(evaluations)).items():
            if name in form and form[name] != stored:
                raise ValueError(f"{run / name} differs from the evaluation of that name in {evaluations}")
            form[name] = stored
    if dest.exists():
        if not dest.is_dir():
            raise ValueError(f"{dest} exists and is not a directory")
        changed = differences(form, dest)
        if changed:
            raise ValueError(
                f"{dest} exists and differs from the stored form of {run} in {', '.join(changed)}; "
                "choose another destination or delete it"
            )
        return False
    tmp = dest.with_name(f".{dest.name}.tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    write_form(form, tmp)
    os.replace(tmp, dest)
    return True
