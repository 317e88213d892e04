"""The paper's world as a dm_control composer scene (Sec. 7.1): robots, pallet, warehouse, task."""

from __future__ import annotations

from dm_control import composer

from paper_repro import rules
from paper_repro.scene.pallet import Pallet
from paper_repro.scene.task import DEFAULT_CONTROL_PERIOD, DEFAULT_MAX_STEPS, TransportTask
from paper_repro.scene.turtlebot import Turtlebot
from paper_repro.scene.warehouse import Warehouse

__all__ = ["Pallet", "TransportTask", "Turtlebot", "Warehouse", "load"]


def load(
    num_robots: int = 1,
    pallet_mass: float = 0.1,
    stage: int = rules.NUM_STAGES,
    action_noise: float = 0.0,
    seed: int | None = None,
    control_period: float = DEFAULT_CONTROL_PERIOD,
    max_steps: int = DEFAULT_MAX_STEPS,
    wall_penalty: str = rules.DEFAULT_WALL_PENALTY,
) -> composer.Environment:
    """The transport task as a ``composer.Environment`` (observation ``state``: eq. 5, ``(R, 6)``)."""
    task = TransportTask(
        num_robots=num_robots,
        pallet_mass=pallet_mass,
        stage=stage,
        action_noise=action_noise,
        control_period=control_period,
        max_steps=max_steps,
        wall_penalty=wall_penalty,
    )
    return composer.Environment(task, random_state=seed, strip_singleton_obs_buffer_dim=True)
