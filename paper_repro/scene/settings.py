"""SceneSettings: what fixes one scene of the paper (Sec. 7.1), validated once, shared by the composer
task, the batched simulator, the Gymnasium / PettingZoo envs, the evaluation and the SB3 cross-check."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from paper_repro import rules
from paper_repro.scene.pallet import DEFAULT_FLOOR_FRICTION, check_floor_friction, pallet_physics
from paper_repro.scene.warehouse import PHYSICS_TIMESTEP

# s; the calibrated default of config/paper.yaml (tested equal). The ROBOTIS TurtleBot3 DQN steps at its
# 5 Hz LiDAR rate, 0.2 s: the *_paper_as_written experiments; it learned nothing in T = 1000 steps
# (docs/modelling.md).
DEFAULT_CONTROL_PERIOD = 0.5
DEFAULT_MAX_STEPS = 1000  # T in Table 2


def check_control_period(control_period: float, physics_timestep: float = PHYSICS_TIMESTEP) -> int:
    """Physics substeps per control step; ``ValueError`` unless the period is a positive multiple of the
    physics timestep."""
    n = round(control_period / physics_timestep)
    if not control_period > 0 or n < 1 or abs(n * physics_timestep - control_period) > 1e-9:
        raise ValueError(
            f"control_period must be a positive multiple of the physics timestep {physics_timestep} s, "
            f"got {control_period!r}"
        )
    return n


@dataclass(frozen=True, kw_only=True)
class SceneSettings:
    """The scene's ten parameters; the defaults are one robot and the light pallet of Sec. 7.2 at the
    calibrated control period. Every value is checked here, once; a bad one is a ``ValueError`` that
    names it."""

    num_robots: int = 1
    """Robots pushing the pallet: 1 (Sec. 7.2) or 2 (Sec. 7.3); beyond the paper 3 or 4."""
    pallet_mass: float = 0.1
    """The paper's pallet mass in kg, 0.1 (light) or 0.3 (heavy), or beyond the paper 0.6 and 1.0, the
    pallets of three and four robots (isotropic floor only): ``scene.pallet.PALLETS``."""
    action_noise: float | tuple[float, ...] = 0.0
    """Eq. 8 sigma on v and w (0: no noise); several values (beyond the paper): each episode draws its
    sigma from them, uniformly (``rules.draw_action_noise``)."""
    control_period: float = DEFAULT_CONTROL_PERIOD
    """Seconds per control step, a multiple of the physics step."""
    max_steps: int = DEFAULT_MAX_STEPS
    """T: control steps before an episode is truncated (Table 2: 1000)."""
    wall_penalty: str = rules.DEFAULT_WALL_PENALTY
    """How a wall contact enters eq. 7: ``replace`` (as printed) or ``add`` (``rules.WALL_PENALTY_MODES``)."""
    wall_penalty_scale: float = rules.DEFAULT_WALL_PENALTY_SCALE
    """The factor on eq. 7's wall penalties (1: as printed; ``rules.DEFAULT_WALL_PENALTY_SCALE``)."""
    together_weight: float = rules.DEFAULT_TOGETHER_WEIGHT
    """Beyond the paper (0: eq. 7 as printed): the weight on the rise of ``rules.together``, the robots
    pushing side by side towards the goal, added to eq. 7's distance terms."""
    state: str = rules.DEFAULT_STATE
    """What each robot's frame holds (``rules.STATE_PARTS``, ``rules.frame``): ``paper`` (eq. 5), and
    beyond it the previous action one-hot, the distances to the four walls, the pallet's yaw, the
    partner."""
    floor_friction: str = DEFAULT_FLOOR_FRICTION
    """How the floor holds the pallet (``scene.pallet.FLOOR_FRICTIONS``): ``axes`` (per-joint friction,
    the runs of the earlier default) or ``isotropic`` (Coulomb's, through a floor contact; config/paper.yaml's
    calibrated default)."""

    def __post_init__(self) -> None:
        rules.check_num_robots(self.num_robots)
        pallet = pallet_physics(self.pallet_mass)
        object.__setattr__(self, "action_noise", rules.check_action_noise(self.action_noise))
        check_control_period(self.control_period)
        if (
            isinstance(self.max_steps, bool)
            or not isinstance(self.max_steps, int | np.integer)
            or self.max_steps < 1
        ):
            raise ValueError(f"max_steps must be a positive integer, got {self.max_steps!r}")
        rules.check_wall_penalty(self.wall_penalty)
        rules.check_non_negative("wall_penalty_scale", self.wall_penalty_scale)
        rules.check_non_negative("together_weight", self.together_weight)
        rules.check_state(self.state)
        if rules.has_partner(self.state) and self.num_robots < 2:
            raise ValueError(f"state {self.state!r} shows each robot its partner: num_robots must be >= 2")
        pallet.sliding_friction(check_floor_friction(self.floor_friction))

    @classmethod
    def of(cls, experiment: Any) -> SceneSettings:
        """The scene of an experiment (``config.Experiment``, or anything with these fields): the one place
        where an experiment's keys become a scene."""
        return cls(**{f.name: getattr(experiment, f.name) for f in dataclasses.fields(cls)})

    def replace(self, **changes: Any) -> SceneSettings:
        """A copy with ``changes`` (checked like the original)."""
        return dataclasses.replace(self, **changes)


ONE_ROBOT = SceneSettings()  # Sec. 7.2: one robot and the light pallet
TWO_ROBOTS = SceneSettings(num_robots=2, pallet_mass=0.3)  # Sec. 7.3: two robots and the heavy pallet
