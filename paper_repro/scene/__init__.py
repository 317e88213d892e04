"""The paper's world as a dm_control composer scene (Sec. 7.1): robots, pallet, warehouse, task."""

from __future__ import annotations

from dm_control import composer

from paper_repro import rules
from paper_repro.scene.pallet import Pallet
from paper_repro.scene.settings import ONE_ROBOT, TWO_ROBOTS, SceneSettings
from paper_repro.scene.task import TransportTask
from paper_repro.scene.turtlebot import Turtlebot
from paper_repro.scene.warehouse import Warehouse

__all__ = [
    "ONE_ROBOT",
    "TWO_ROBOTS",
    "Pallet",
    "SceneSettings",
    "TransportTask",
    "Turtlebot",
    "Warehouse",
    "load",
]


def load(
    settings: SceneSettings = ONE_ROBOT,
    stage: int = rules.NUM_STAGES,
    seed: int | None = None,
) -> composer.Environment:
    """The transport task of ``settings`` as a ``composer.Environment`` (observation ``state``: each robot's
    frame of ``settings.state``, ``(R, rules.frame_size(settings.state))``; eq. 5 by default), spawning in
    region-growing ``stage``."""
    task = TransportTask(settings, stage=stage)
    return composer.Environment(task, random_state=seed, strip_singleton_obs_buffer_dim=True)
