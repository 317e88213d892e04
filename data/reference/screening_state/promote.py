"""How data/reference/single_region/ (with its q_single_each and single_region_heavy evaluations) was made
from the issue-25 screening runs of single_region_last_action_add_deep_isotropic_m4000, whose resolved
experiment is today's calibrated single_region but for its name (data/reference/single_region/README.md):
the files are copied and the experiment's name is replaced in config.json, the model files and the
evaluations' summaries. Weights, logs and every number are left as they are. From the project root:
python data/reference/screening_state/promote.py"""

import json
import shutil
from pathlib import Path

import torch

SCREEN = Path("data/reference/screening_state/single_region_last_action_add_deep_isotropic_m4000")
OLD, NEW = SCREEN.name, "single_region"
RUN_FILES = ["config.json", "episodes.csv", "evals.csv", "updates.csv", "timing.json", "train.log"]
RUN_FILES += ["model.pt", "model_best.pt", "model_last.pt"]
RUN_FILES += [f"eval_{p}.{x}" for p in ("noise0", "noise0_eps0.05", "best_noise0") for x in ("json", "csv")]
BASELINES = {"q_single_each": "q_single_each_noise0", "single_region_heavy": "single_on_heavy_noise0"}


def renamed_json(path: Path) -> None:
    """config.json holds the experiment ({"name": ...}); an evaluation's summary, its name as "experiment"
    and, for the run's own evaluations, as "evaluation"."""
    text = path.read_text()
    stored = json.loads(text)
    if isinstance(stored["experiment"], dict):
        assert stored["experiment"]["name"] == OLD, path
        stored["experiment"]["name"] = NEW
    else:
        assert stored["experiment"] == OLD, path
        stored |= {key: NEW for key in ("experiment", "evaluation") if stored[key] == OLD}
    path.write_text(json.dumps(stored, indent=2) + "\n" * text.endswith("\n"))


def renamed_model(path: Path) -> None:
    stored = torch.load(path, map_location="cpu", weights_only=True)
    assert stored["experiment"]["name"] == OLD, path
    stored["experiment"]["name"] = NEW
    torch.save(stored, path)


for seed in (0, 1, 2):
    source, run = SCREEN / f"seed{seed}", Path("data/reference") / NEW / f"seed{seed}"
    run.mkdir(parents=True, exist_ok=True)
    for name in RUN_FILES:
        shutil.copyfile(source / name, run / name)
        if name.endswith(".pt"):
            renamed_model(run / name)
        elif name.endswith(".json") and name != "timing.json":
            renamed_json(run / name)
    for evaluation, stem in BASELINES.items():
        out = Path("data/reference") / evaluation
        out.mkdir(exist_ok=True)
        for suffix in (".json", ".csv"):
            shutil.copyfile(source / f"{stem}{suffix}", out / f"seed{seed}_noise0{suffix}")
        renamed_json(out / f"seed{seed}_noise0.json")
