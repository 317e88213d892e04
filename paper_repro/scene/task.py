"""TransportTask: one or two TurtleBots push a pallet to the goal (Sec. 3, 5; eq. 5, 7, 8; Table 1)."""

from __future__ import annotations

import numpy as np
from dm_control import composer, mjcf
from dm_control.composer.observation import observable
from dm_env import specs

from paper_repro import rules
from paper_repro.scene.pallet import Pallet
from paper_repro.scene.settings import ONE_ROBOT, SceneSettings
from paper_repro.scene.turtlebot import Turtlebot
from paper_repro.scene.warehouse import PHYSICS_TIMESTEP, Warehouse


class TransportTask(composer.Task):
    """The paper's MDP as a composer task.

    Action: one integer 0..5 per robot (Table 1). Observation ``state``: each robot's frame of
    ``settings.state`` (``rules.frame``; ``paper``: eq. 5), ``(R, frame_size)``.
    Reward: eq. 7, with wall contacts collected over every physics substep of the control step. The
    episode ends on success (discount 0) or after ``max_steps`` control steps (truncation, discount 1).
    ``settings``: the robots, pallet, noise, control period, T and wall penalty (:class:`SceneSettings`).
    """

    def __init__(
        self,
        settings: SceneSettings = ONE_ROBOT,
        stage: int = rules.NUM_STAGES,
    ) -> None:
        if not isinstance(settings, SceneSettings):
            raise TypeError(f"settings must be a SceneSettings, got {type(settings).__name__}: {settings!r}")
        self.settings = settings
        self.stage = stage

        self._arena = Warehouse()
        self._robots = [Turtlebot(name=f"robot_{i}") for i in range(self.settings.num_robots)]
        for robot in self._robots:
            self._arena.attach(robot)
        self._pallet = Pallet(mass=settings.pallet_mass, floor_friction=settings.floor_friction)
        self._arena.attach(self._pallet)
        if self._pallet.floor_contact is not None:
            self._arena.hold_on_floor(**self._pallet.floor_contact)
        self.set_timesteps(control_timestep=settings.control_period, physics_timestep=PHYSICS_TIMESTEP)

        self._index_cache = None
        self._last_actions = np.full(self.num_robots, rules.NO_ACTION, dtype=np.int64)
        self._action_noise = 0.0  # drawn by each episode's start
        self._task_observables = {"state": observable.Generic(self.observation)}
        self._task_observables["state"].enabled = True
        self._reset_episode_counters()

    # --- composition -------------------------------------------------------------------------------
    @property
    def root_entity(self) -> Warehouse:
        return self._arena

    @property
    def task_observables(self) -> dict:
        return self._task_observables

    @property
    def num_robots(self) -> int:
        return self.settings.num_robots

    @property
    def max_steps(self) -> int:
        return int(self.settings.max_steps)

    @property
    def stage(self) -> int:
        """Region-growing stage j in 1..H used by the next ``initialize_episode``."""
        return self._stage

    @stage.setter
    def stage(self, value: int) -> None:
        self._stage = int(rules.check_stage(value))

    def _indices(self, physics: mjcf.Physics) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """qpos indices of robots (R, 3) and pallet (3,), ctrl indices of drive and turn (R,) each; cached
        per compiled model, since the hooks ask for them at every substep."""
        model = physics.model.ptr
        if self._index_cache is None or self._index_cache[0] is not model:
            robots = np.stack([physics.bind(list(r.joints)).qposadr for r in self._robots])
            pallet = np.asarray(physics.bind(list(self._pallet.joints)).qposadr)
            drive = np.asarray(physics.bind([r.drive for r in self._robots]).element_id)
            turn = np.asarray(physics.bind([r.turn for r in self._robots]).element_id)
            self._index_cache = (model, robots, pallet, drive, turn)
        return self._index_cache[1:]

    def qpos_indices(self, physics: mjcf.Physics) -> tuple[np.ndarray, np.ndarray]:
        """Indices into ``qpos`` of the robots' ``(R, 3)`` and the pallet's ``(3,)`` (x, y, yaw)."""
        return self._indices(physics)[:2]

    def actuator_indices(self, physics: mjcf.Physics) -> tuple[np.ndarray, np.ndarray]:
        """Indices into ``ctrl`` of the robots' forward-speed and yaw-rate actuators, ``(R,)`` each."""
        return self._indices(physics)[2:]

    # --- poses -------------------------------------------------------------------------------------
    def poses(self, physics: mjcf.Physics) -> tuple[np.ndarray, np.ndarray]:
        """Current ``(robots (R, 3), pallet (3,))`` poses."""
        robots, pallet = self.qpos_indices(physics)
        qpos = physics.data.qpos
        return qpos[robots].copy(), qpos[pallet].copy()

    def set_poses(self, physics: mjcf.Physics, robots: list | np.ndarray, pallet: list | np.ndarray) -> None:
        """Place every body at rest: ``robots`` ``[(x, y, yaw), ...]``, ``pallet`` ``(x, y, yaw)``."""
        robots = np.asarray(robots, dtype=float)
        pallet = np.asarray(pallet, dtype=float)
        if robots.shape != (self.num_robots, 3):
            raise ValueError(f"robots must have shape ({self.num_robots}, 3), got {robots.shape}")
        if pallet.shape != (3,):
            raise ValueError(f"pallet must have shape (3,), got {pallet.shape}")
        robot_idx, pallet_idx = self.qpos_indices(physics)
        physics.data.qpos[robot_idx] = robots
        physics.data.qpos[pallet_idx] = pallet
        physics.data.qvel[:] = 0.0
        physics.forward()
        self._prev_poses = (robots, pallet)
        self._last_actions = np.full(self.num_robots, rules.NO_ACTION, dtype=np.int64)

    @property
    def action_noise(self) -> float:
        """Eq. 8 sigma of this episode (``settings.action_noise``, or the one drawn from its values)."""
        return self._action_noise

    @property
    def last_actions(self) -> np.ndarray:
        """Each robot's action of the last control step, ``(R,)`` (``rules.NO_ACTION`` before the first)."""
        return self._last_actions.copy()

    def observation(self, physics: mjcf.Physics) -> np.ndarray:
        """Every robot's frame (``rules.frame`` of ``settings.state``), ``(R, frame_size)``."""
        return rules.frame(*self.poses(physics), self._last_actions, self.settings.state)

    # --- episode -----------------------------------------------------------------------------------
    def _reset_episode_counters(self) -> None:
        self._steps = 0
        self._reward = 0.0
        self._success = False
        self._pallet_wall = False
        self._robot_wall = np.zeros(self.num_robots, dtype=bool)

    def initialize_episode(self, physics: mjcf.Physics, random_state: np.random.RandomState) -> None:
        """Spawn the pallet and robots in the current stage's region (Algorithm 1, line 6)."""
        rng = np.random.default_rng(random_state.randint(2**32, dtype=np.uint64))
        robots, pallet = rules.sample_spawn(rng, 1, self.num_robots, self._stage)
        self.set_poses(physics, robots[0], pallet[0])
        self._action_noise = float(rules.draw_action_noise(self.settings.action_noise, rng, 1)[0])
        self._reset_episode_counters()

    def action_spec(self, physics: mjcf.Physics) -> specs.BoundedArray:
        return specs.BoundedArray(
            shape=(self.num_robots,),
            dtype=np.int64,
            minimum=0,
            maximum=rules.NUM_ACTIONS - 1,
            name="\t".join(f"robot_{i}" for i in range(self.settings.num_robots)),
        )

    def before_step(
        self, physics: mjcf.Physics, action: np.ndarray, random_state: np.random.RandomState
    ) -> None:
        action = rules.check_actions(action, (self.num_robots,))
        self._last_actions = action.copy()
        v, w = rules.action_velocities(action)
        v, w = rules.add_action_noise(v, w, self.action_noise, random_state)  # eq. 8
        drive, turn = self.actuator_indices(physics)
        physics.data.ctrl[drive] = v
        physics.data.ctrl[turn] = w
        self._prev_poses = self.poses(physics)
        self._pallet_wall = False
        self._robot_wall = np.zeros(self.num_robots, dtype=bool)

    def after_substep(self, physics: mjcf.Physics, random_state: np.random.RandomState) -> None:
        pallet_wall, robot_wall = rules.wall_contacts(*self.poses(physics))
        self._pallet_wall |= bool(pallet_wall)
        self._robot_wall |= robot_wall

    def after_step(self, physics: mjcf.Physics, random_state: np.random.RandomState) -> None:
        reward, success = rules.reward(
            *self._prev_poses,
            *self.poses(physics),
            self._pallet_wall,
            self._robot_wall,
            self.settings.wall_penalty,
            self.settings.wall_penalty_scale,
            self.settings.together_weight,
        )
        self._reward, self._success = float(reward), bool(success)
        self._steps += 1

    def get_reward(self, physics: mjcf.Physics) -> float:
        return self._reward

    def should_terminate_episode(self, physics: mjcf.Physics) -> bool:
        return self._success or self._steps >= self.max_steps

    def get_discount(self, physics: mjcf.Physics) -> float:
        return 0.0 if self._success else 1.0

    @property
    def wall_contacts(self) -> tuple[bool, np.ndarray]:
        """Whether the pallet and each robot touched a wall during the last control step."""
        return self._pallet_wall, self._robot_wall.copy()
