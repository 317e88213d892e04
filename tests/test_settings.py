"""The learner settings: one default per key (the calibrated one), validation, and the copy of an
experiment's learner keys into the settings of its update."""

import dataclasses

import pytest

from paper_repro.config import load_config, load_experiment, resolve
from paper_repro.learn.settings import LearnerSettings, UpdateSettings


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"loss": "l1"}, "loss"),
        ({"gamma": 1.5}, "gamma"),
        ({"lr": 0.0}, "lr"),
        ({"huber_delta": -1.0}, "huber_delta"),
        ({"grad_clip": 0.0}, "grad_clip"),
        ({"advantage_alpha": 1.0}, "advantage_alpha"),
        ({"n_step": 0}, "n_step"),
        ({"conservative_data": "some"}, "conservative_data"),
        ({"bcq_threshold": 1.0}, "bcq_threshold"),
        ({"adam_betas": (0.9, 1.0)}, "adam_betas"),
        ({"adam_eps": -1.0}, "adam_eps"),
    ],
)
def test_settings_validation(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        UpdateSettings(**kwargs)


def test_defaults_are_the_calibrated_ones() -> None:
    """What config/paper.yaml's experiments train with; Table 2 / eq. 4 is what *_paper_as_written sets."""
    s = UpdateSettings()
    assert (s.gamma, s.lr, s.loss, s.double_dqn, s.grad_clip) == (0.97, 1e-4, "huber", True, 10.0)
    assert s.n_step == 5
    assert (s.conservative_alpha, s.advantage_alpha, s.demo_margin_weight, s.bcq_threshold) == (0, 0, 0, 0)
    assert (s.conservative_data, s.demo_margin) == ("all", 0.05)
    assert UpdateSettings.from_experiment(load_experiment("config/paper.yaml", "single_region")) == s
    with pytest.raises(ValueError, match="'mse', 'huber'"):
        UpdateSettings(loss="l2")


def test_from_experiment_carries_every_learner_key() -> None:
    config = load_config("config/extensions.yaml")
    for name in config["experiments"]:
        experiment = resolve(config, name)
        settings = UpdateSettings.from_experiment(experiment)
        for field in dataclasses.fields(LearnerSettings):
            assert getattr(settings, field.name) == getattr(experiment, field.name), (name, field.name)
    changed = {
        "gamma": 0.5, "lr": 0.02, "loss": "mse", "double_dqn": False, "grad_clip": None,
        "conservative_alpha": 0.3, "advantage_alpha": 0.2, "n_step": 3, "conservative_data": "demonstrations",
        "demo_margin_weight": 0.7, "demo_margin": 0.6, "bcq_threshold": 0.25,
    }  # fmt: skip
    settings = UpdateSettings.from_experiment(experiment.replace(**changed))
    assert {k: getattr(settings, k) for k in changed} == changed
    assert all(getattr(UpdateSettings(), k) != v for k, v in changed.items())  # each one really changed
