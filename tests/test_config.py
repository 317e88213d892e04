"""Config files: inheritance, validation errors that name the key, overrides."""

import dataclasses
from pathlib import Path

import pytest
import yaml

from paper_repro import rules
from paper_repro.config import (
    ConfigError,
    Experiment,
    load_config,
    load_experiment,
    resolve,
    validate_config,
)
from paper_repro.learn.settings import LearnerSettings
from paper_repro.scene.settings import DEFAULT_CONTROL_PERIOD

CONFIG_FILES = sorted(Path("config").glob("*.yaml"))
LEARNER_KEYS = [f.name for f in dataclasses.fields(LearnerSettings)]


def _paper() -> dict:
    with open("config/paper.yaml") as f:
        return yaml.safe_load(f)


def _write(tmp_path, document: dict):
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(document))
    return path


def test_paper_as_written_holds_table2_and_eq4():
    e = load_experiment("config/extensions.yaml", "single_region_paper_as_written")
    assert (e.gamma, e.lr, e.epsilon_initial, e.epsilon_final, e.batch_size) == (0.999, 0.001, 1.0, 0.1, 512)
    assert (e.replay_capacity, e.target_update) == (10**7, 20)
    assert (e.num_stages, e.episodes, e.max_steps, e.iterations) == (4, 2000, 1000, 100)
    assert (e.num_robots, e.pallet_mass, e.curriculum) == (1, 0.1, "region")
    assert (e.loss, e.double_dqn, e.grad_clip, e.frames, e.control_period) == ("mse", False, None, 1, 0.2)
    assert (e.n_step, e.advantage_alpha, e.dueling) == (1, 0.0, False)  # eq. 4's one-step target
    assert load_experiment("config/extensions.yaml", "single_none_paper_as_written").curriculum == "none"


def test_calibrated_default_changes_only_the_calibrated_keys():
    paper = load_experiment("config/extensions.yaml", "single_region_paper_as_written").to_dict()
    calibrated = load_experiment("config/paper.yaml", "single_region").to_dict()
    changed = {k for k in paper if paper[k] != calibrated[k]}
    calibrated_keys = {"control_period", "loss", "double_dqn", "grad_clip", "lr", "frames", "gamma", "n_step"}
    calibrated_keys |= {"state", "wall_penalty", "episodes"}  # calibrated: eq. 5, eq. 7, Table 2's M
    # and the validation episode length, the same 150 s at either control period (300 x 0.5 s, 750 x 0.2 s)
    assert changed == {"name", "eval_max_steps"} | calibrated_keys
    assert (paper["state"], paper["wall_penalty"], paper["episodes"]) == ("paper", "replace", 2000)
    calibrated_25 = (calibrated["state"], calibrated["wall_penalty"], calibrated["episodes"])
    assert calibrated_25 == ("last_action", "add", 4000)
    assert (
        paper["eval_max_steps"] * paper["control_period"]
        == calibrated["eval_max_steps"] * calibrated["control_period"]
    )


def test_one_control_period_default():
    """The scene's default control period is the config's."""
    assert _paper()["defaults"]["control_period"] == DEFAULT_CONTROL_PERIOD


def test_the_schema_describes_every_experiment_field_and_nothing_else():
    with open("config/schema.yaml") as f:
        properties = set(yaml.safe_load(f)["$defs"]["partial_experiment"]["properties"]) - {"inherit"}
    fields = {f.name for f in dataclasses.fields(Experiment)} - {"name"}
    assert sorted(fields - properties) == [], "Experiment fields without an entry in config/schema.yaml"
    assert sorted(properties - fields) == [], "config/schema.yaml keys that are no Experiment field"
    assert set(LEARNER_KEYS) <= fields  # Experiment inherits them
    # the learner keys' defaults are valid values of the schema
    validate_config({"defaults": dataclasses.asdict(LearnerSettings()), "experiments": {"e": {}}})


def test_no_config_file_restates_a_learner_default():
    """A learner key's one default is its LearnerSettings field; a config's defaults never hold one."""
    for path in CONFIG_FILES:
        with path.open() as f:
            document = yaml.safe_load(f)
        for section in ("defaults", "overrides"):
            stated = sorted(set(document.get(section) or {}) & set(LEARNER_KEYS))
            assert stated == [], f"{path}: {section} states the learner key(s) {stated}"


def test_config_readme_documents_every_workflow_key():
    text = Path("config/README.md").read_text()
    with open("config/schema.yaml") as f:
        workflow = yaml.safe_load(f)["properties"]["workflow"]["properties"]
    assert [k for k in workflow if f"| `{k}` |" not in text] == []


def test_inheritance_changes_only_the_listed_keys():
    config = load_config("config/paper.yaml")
    base, child = resolve(config, "single_none"), resolve(config, "single_region")
    diff = {k for k, v in base.to_dict().items() if child.to_dict()[k] != v}
    assert diff == {"name", "curriculum"}


def test_unknown_experiment_lists_the_valid_names():
    with pytest.raises(
        ConfigError, match="unknown experiment 'nope'; valid names: single_none, single_region"
    ):
        load_experiment("config/paper.yaml", "nope")


def test_wrong_type_names_the_key(tmp_path):
    doc = _paper()
    doc["experiments"]["single_none"]["episodes"] = "many"
    with pytest.raises(
        ConfigError, match="experiments.single_none.episodes: 'many' is not of type 'integer'"
    ):
        load_config(_write(tmp_path, doc))


def test_unknown_key_is_rejected(tmp_path):
    doc = _paper()
    doc["defaults"]["learning_rate"] = 0.1
    with pytest.raises(ConfigError, match="learning_rate"):
        load_config(_write(tmp_path, doc))


def test_missing_key_is_named(tmp_path):
    doc = _paper()
    del doc["defaults"]["batch_size"]
    with pytest.raises(ConfigError, match=r"missing key\(s\) batch_size"):
        load_experiment(_write(tmp_path, doc), "single_none")


def test_a_learner_key_no_file_sets_takes_its_default_but_a_stored_run_must_hold_it():
    e = load_experiment("config/paper.yaml", "single_region")
    assert (e.gamma, e.demo_margin) == (LearnerSettings().gamma, LearnerSettings().demo_margin)
    stored = e.to_dict()
    assert Experiment.from_dict(stored) == e
    del stored["demo_margin"]
    with pytest.raises(ConfigError, match=r"run/config.json: missing key\(s\) demo_margin"):
        Experiment.from_dict(stored, where="run/config.json")


def test_inherit_errors(tmp_path):
    doc = _paper()
    doc["experiments"]["single_none"]["inherit"] = "single_region"
    with pytest.raises(ConfigError, match="inherit cycle"):
        load_experiment(_write(tmp_path, doc), "single_region")
    doc["experiments"]["single_none"]["inherit"] = "ghost"
    with pytest.raises(ConfigError, match="unknown experiment 'ghost'"):
        load_experiment(_write(tmp_path, doc), "single_none")


def test_unreadable_files_name_the_file(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        load_config(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("defaults: [unclosed")
    with pytest.raises(ConfigError, match="bad.yaml is not valid YAML"):
        load_config(bad)


def test_overrides_are_validated():
    e = load_experiment("config/paper.yaml", "single_region", {"episodes": 12, "num_envs": 2})
    assert (e.episodes, e.num_envs) == (12, 2)
    with pytest.raises(ConfigError, match="key episodes: 0 is less than the minimum of 1"):
        load_experiment("config/paper.yaml", "single_region", {"episodes": 0})
    with pytest.raises(ConfigError, match="unknown override key"):
        load_experiment("config/paper.yaml", "single_region", {"episodez": 3})


def test_action_noise_of_several_values_round_trips(tmp_path):
    doc = _paper()
    doc["experiments"]["single_none"]["action_noise"] = [0, 0.5, 1]
    experiment = load_experiment(_write(tmp_path, doc), "single_none")
    assert experiment.action_noise == (0, 0.5, 1)
    assert Experiment.from_dict(experiment.to_dict()) == experiment
    doc["experiments"]["single_none"]["action_noise"] = []
    with pytest.raises(ConfigError, match="experiments.single_none.action_noise"):
        load_config(_write(tmp_path, doc))


def test_the_schema_lists_every_state():
    with open("config/schema.yaml") as f:
        schema = yaml.safe_load(f)
    assert tuple(schema["$defs"]["partial_experiment"]["properties"]["state"]["enum"]) == rules.STATES
