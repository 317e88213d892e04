"""BatchedTransport: N copies of the composer scene's compiled model, stepped by ``mujoco.rollout``.

The model is the one ``TransportTask`` compiles (never a second hand-written XML). Between control steps
there is only vectorized numpy: actions -> (v, w) (Table 1, eq. 8) -> controls, one ``rollout`` call for
all environments and all physics substeps of the control step, then eq. 5, eq. 7 and the wall contacts of
every substep from ``paper_repro.rules``.
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import mujoco
import numpy as np
from dm_control import mjcf
from mujoco import rollout

from paper_repro import rules
from paper_repro.scene.settings import ONE_ROBOT, SceneSettings
from paper_repro.scene.task import TransportTask

STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS


class BatchedTransport:
    """``num_envs`` independent transport episodes stepped together.

    ``step(actions)`` returns ``obs (E, R, F), reward (E,), terminated (E,), truncated (E,), info``.
    An env that finished (success or ``max_steps``) keeps its final observation in ``obs`` (and in
    ``info["final_observation"]``) until it is reset: either explicitly with ``reset(mask=...)``, or by
    itself at the next ``step``, which then ignores that env's action, spawns it with the stage from
    ``set_stage`` and reports ``info["reset"]`` with reward 0 (gymnasium's next-step autoreset).
    ``settings``: the scene (:class:`~paper_repro.scene.settings.SceneSettings`) compiled once for all envs.
    ``obs`` holds each robot's frame of ``settings.state`` (``rules.frame``; F = ``rules.frame_size``, 6 for
    eq. 5), from the poses and each robot's action of the env's last step (none after a spawn).
    """

    def __init__(
        self,
        num_envs: int,
        settings: SceneSettings = ONE_ROBOT,
        seed: int | Sequence[int] = 0,
        nthread: int | None = None,
        stage: int = rules.NUM_STAGES,
    ) -> None:
        if not isinstance(num_envs, int | np.integer) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        self.task = TransportTask(settings)
        self._physics = mjcf.Physics.from_mjcf_model(self.task.root_entity.mjcf_model)
        self.model: mujoco.MjModel = self._physics.model.ptr
        self.num_envs = int(num_envs)
        self.settings = settings
        self.num_robots = self.task.num_robots
        self.max_steps = self.task.max_steps
        self.n_substeps = self.task.physics_steps_per_control_step
        self._robot_qpos, self._pallet_qpos = self.task.qpos_indices(self._physics)
        self._drive, self._turn = self.task.actuator_indices(self._physics)

        # Full-physics state layout: [time, qpos, qvel, act, ...].
        m = self.model
        self._qpos0 = mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_TIME)
        self._qvel0 = mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_TIME | mujoco.mjtState.mjSTATE_QPOS)
        data = mujoco.MjData(m)
        template = np.empty(mujoco.mj_stateSize(m, STATE_SPEC))
        mujoco.mj_getState(m, data, template, STATE_SPEC)
        self._state_template = template
        self._state = np.tile(template, (self.num_envs, 1))
        self._trajectory = np.empty((self.num_envs, self.n_substeps, template.size))

        nthread = min(os.cpu_count() or 1, self.num_envs) if nthread is None else int(nthread)
        if nthread < 0:
            raise ValueError(f"nthread must be >= 0, got {nthread}")
        # One thread rolls out on the calling thread: a pool of one only adds a hand-off per step.
        pool = nthread if nthread > 1 else 0
        self._rollout = rollout.Rollout(nthread=pool)
        self._datas = [mujoco.MjData(m) for _ in range(max(pool, 1))]

        self.reseed(seed)
        self._stage = np.full(self.num_envs, rules.check_stage(stage), dtype=np.int64)
        self._steps = np.zeros(self.num_envs, dtype=np.int64)
        self._needs_reset = np.ones(self.num_envs, dtype=bool)
        self._last_actions = np.full((self.num_envs, self.num_robots), rules.NO_ACTION, dtype=np.int64)
        self._action_noise = np.zeros(self.num_envs)  # each env's eq. 8 sigma, drawn by its episode's start

    def reseed(self, seed: int | Sequence[int]) -> None:
        """The random streams of the spawns and the action noise: one for the whole batch (an int), or one
        per env (``num_envs`` ints), with which env k draws what a one-env ``BatchedTransport`` seeded
        ``[seed[k]]`` draws over the same episodes (``paper_repro.envs``: the vector env equals N single
        envs)."""
        self._per_env = np.ndim(seed) != 0
        seeds = list(seed) if self._per_env else [seed]
        if self._per_env and len(seeds) != self.num_envs:
            raise ValueError(f"seed must be an int or {self.num_envs} ints, got {len(seeds)}")
        streams = [np.random.SeedSequence(int(s)).spawn(2) for s in seeds]
        self._spawn_rngs = [np.random.default_rng(spawn) for spawn, _ in streams]
        self._noise_rngs = [np.random.default_rng(noise) for _, noise in streams]

    def set_action_noise(self, sigma: float | tuple[float, ...]) -> None:
        """Eq. 8 sigma of the steps from now on (the one setting the compiled model does not depend on:
        an evaluation sweeps it over one build); several values: each episode that starts from now on
        draws its own."""
        self.settings = self.settings.replace(action_noise=sigma)
        if np.ndim(self.settings.action_noise) == 0:
            self._action_noise[:] = self.settings.action_noise

    @property
    def action_noise(self) -> np.ndarray:
        """Each env's eq. 8 sigma in its current episode ``(E,)``."""
        return self._action_noise.copy()

    # --- poses -------------------------------------------------------------------------------------
    def _poses_of(self, states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        qpos = states[..., self._qpos0 : self._qvel0]
        return qpos[..., self._robot_qpos], qpos[..., self._pallet_qpos]

    def poses(self) -> tuple[np.ndarray, np.ndarray]:
        """Current ``(robots (E, R, 3), pallet (E, 3))`` poses."""
        return self._poses_of(self._state)

    def set_poses(
        self, robot_poses: np.ndarray, pallet_pose: np.ndarray, mask: np.ndarray | None = None
    ) -> None:
        """Place the bodies of every env (or of the envs in ``mask``) at rest and start a new episode."""
        idx = np.arange(self.num_envs) if mask is None else np.flatnonzero(mask)
        robot_poses = np.asarray(robot_poses, dtype=float)
        pallet_pose = np.asarray(pallet_pose, dtype=float)
        if robot_poses.shape != (idx.size, self.num_robots, 3):
            raise ValueError(
                f"robot_poses must have shape {(idx.size, self.num_robots, 3)}, got {robot_poses.shape}"
            )
        if pallet_pose.shape != (idx.size, 3):
            raise ValueError(f"pallet_pose must have shape {(idx.size, 3)}, got {pallet_pose.shape}")
        state = np.tile(self._state_template, (idx.size, 1))
        qpos = state[:, self._qpos0 : self._qvel0]
        qpos[:, self._robot_qpos] = robot_poses
        qpos[:, self._pallet_qpos] = pallet_pose
        self._state[idx] = state
        self._steps[idx] = 0
        self._needs_reset[idx] = False
        self._last_actions[idx] = rules.NO_ACTION
        self._draw_action_noise(idx)

    def _draw_action_noise(self, idx: np.ndarray) -> None:
        """Each new episode's sigma, from the noise stream of the batch or of its env."""
        noise = self.settings.action_noise
        if not self._per_env:
            self._action_noise[idx] = rules.draw_action_noise(noise, self._noise_rngs[0], idx.size)
        else:
            for i in idx:
                self._action_noise[i] = rules.draw_action_noise(noise, self._noise_rngs[i], 1)[0]

    # --- episodes ----------------------------------------------------------------------------------
    def set_stage(self, stage: int | np.ndarray) -> None:
        """Region-growing stage (scalar or per env ``(E,)``) of the episodes that start from now on."""
        self._stage[:] = np.broadcast_to(rules.check_stage(stage), (self.num_envs,))

    def reset(self, stage: int | np.ndarray | None = None, mask: np.ndarray | None = None) -> np.ndarray:
        """Spawn new episodes in every env (or those in ``mask``) and return ``obs (E, R, F)``."""
        if stage is not None:
            self.set_stage(stage)
        mask = np.ones(self.num_envs, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
        if mask.shape != (self.num_envs,):
            raise ValueError(f"mask must have shape ({self.num_envs},), got {mask.shape}")
        self._spawn(mask)
        return self.observe()

    def _spawn(self, mask: np.ndarray) -> None:
        idx = np.flatnonzero(mask)
        if not idx.size:
            return
        if not self._per_env:
            robots, pallet = rules.sample_spawn(
                self._spawn_rngs[0], idx.size, self.num_robots, self._stage[idx]
            )
        else:  # each env from its own stream
            draws = [
                rules.sample_spawn(self._spawn_rngs[i], 1, self.num_robots, self._stage[[i]]) for i in idx
            ]
            robots, pallet = (np.concatenate(part) for part in zip(*draws, strict=True))
        self.set_poses(robots, pallet, mask)

    def controls(self, actions: np.ndarray, moving: np.ndarray | None = None) -> np.ndarray:
        """Table 1 and eq. 8: actuator controls ``(E, nu)`` for validated actions ``(E, R)``, held over the
        control step. The action noise is drawn for every env from the one stream (so that it does not
        depend on which envs move), or, with a stream per env, for the envs that move (``moving``, all
        when ``None``): an env's stream then follows its own episodes only."""
        v, w = rules.action_velocities(actions)
        if not self._per_env:
            v, w = rules.add_action_noise(v, w, self._action_noise[: len(actions)], self._noise_rngs[0])
        else:
            moving = np.ones(len(actions), dtype=bool) if moving is None else moving
            v, w = v.copy(), w.copy()
            for k in np.flatnonzero(moving):
                v[k : k + 1], w[k : k + 1] = rules.add_action_noise(
                    v[k : k + 1], w[k : k + 1], self._action_noise[k], self._noise_rngs[k]
                )
        ctrl = np.zeros((len(actions), self.model.nu))
        ctrl[:, self._drive] = v
        ctrl[:, self._turn] = w
        return ctrl

    @property
    def last_actions(self) -> np.ndarray:
        """Each robot's action of its env's last step ``(E, R)`` (``rules.NO_ACTION`` after a spawn)."""
        return self._last_actions.copy()

    def observe(self) -> np.ndarray:
        """Every robot's frame (``rules.frame`` of ``settings.state``) at the current poses, ``(E, R, F)``."""
        return rules.frame(*self.poses(), self._last_actions, self.settings.state)

    def step(
        self, actions: np.ndarray, active: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        """One control step of every env (see the class docstring for finished envs).

        ``active (E,)`` limits the step to some envs: the others stay frozen (no physics, no reset, reward 0).
        """
        actions = rules.check_actions(actions, (self.num_envs, self.num_robots))
        active = np.ones(self.num_envs, dtype=bool) if active is None else np.asarray(active, dtype=bool)
        if active.shape != (self.num_envs,):
            raise ValueError(f"active must have shape ({self.num_envs},), got {active.shape}")
        resetting = self._needs_reset & active
        self._spawn(resetting)
        moving = active & ~resetting
        prev_robots, prev_pallet = self.poses()
        ctrl = self.controls(actions, moving)

        # One rollout over the moving envs and every substep; wall contacts at each substep.
        idx = np.flatnonzero(moving)
        pallet_wall = np.zeros(self.num_envs, dtype=bool)
        robot_wall = np.zeros((self.num_envs, self.num_robots), dtype=bool)
        if idx.size:
            full = idx.size == self.num_envs
            trajectory = self._trajectory if full else np.empty((idx.size, *self._trajectory.shape[1:]))
            self._rollout.rollout(
                self.model,
                self._datas,
                self._state[idx],
                ctrl[idx, None, :],
                nstep=self.n_substeps,
                state=trajectory,
            )
            touch_pallet, touch_robot = rules.wall_contacts(*self._poses_of(trajectory))
            pallet_wall[idx], robot_wall[idx] = touch_pallet.any(axis=1), touch_robot.any(axis=1)
            self._state[idx] = trajectory[:, -1]

        # Eq. 7 over the whole control step.
        robots, pallet = self.poses()
        reward, terminated = rules.reward(
            prev_robots, prev_pallet, robots, pallet, pallet_wall, robot_wall, self.settings.wall_penalty,
            self.settings.wall_penalty_scale, self.settings.together_weight,
        )  # fmt: skip
        reward = np.where(moving, reward, 0.0)
        terminated &= moving
        self._steps[idx] += 1
        self._last_actions[idx] = actions[idx]
        truncated = moving & (self._steps >= self.max_steps) & ~terminated
        done = terminated | truncated
        self._needs_reset[moving] = done[moving]
        obs = rules.frame(robots, pallet, self._last_actions, self.settings.state)
        info = {
            "robot_poses": robots,
            "pallet_pose": pallet,
            "pallet_wall": pallet_wall,
            "robot_wall": robot_wall,
            "steps": self._steps.copy(),
            "reset": resetting,
            "final_observation": obs[done],
        }
        return obs, reward, terminated, truncated, info

    def state_dict(self) -> dict:
        """Everything that fixes the future of the batch (for checkpoints)."""
        return {
            "state": self._state.copy(),
            "steps": self._steps.copy(),
            "needs_reset": self._needs_reset.copy(),
            "last_actions": self._last_actions.copy(),
            "action_noise": self._action_noise.copy(),
            "stage": self._stage.copy(),
            "per_env_streams": self._per_env,
            "spawn_rngs": [rng.bit_generator.state for rng in self._spawn_rngs],
            "noise_rngs": [rng.bit_generator.state for rng in self._noise_rngs],
        }

    def load_state_dict(self, state: dict) -> None:
        if state["state"].shape != self._state.shape:
            raise ValueError(
                f"simulator state has shape {state['state'].shape}, expected {self._state.shape}"
            )
        self._state[...] = state["state"]
        self._steps[...] = state["steps"]
        self._needs_reset[...] = state["needs_reset"]
        if "last_actions" in state:
            self._last_actions[...] = state["last_actions"]
        elif rules.has_last_action(self.settings.state):  # a checkpoint from before the key
            raise ValueError("simulator state lacks the robots' previous actions (last_actions)")
        if "action_noise" in state:
            self._action_noise[...] = state["action_noise"]
        elif np.ndim(self.settings.action_noise) == 0:  # a checkpoint from before per-episode sigmas
            self._action_noise[:] = self.settings.action_noise
        else:
            raise ValueError("simulator state lacks each env's eq. 8 sigma (action_noise)")
        self._stage[...] = state["stage"]
        if state["per_env_streams"] != self._per_env or len(state["spawn_rngs"]) != len(self._spawn_rngs):
            raise ValueError("simulator state has another number of random streams (seed: int or per env)")
        for rngs, states in (
            (self._spawn_rngs, state["spawn_rngs"]),
            (self._noise_rngs, state["noise_rngs"]),
        ):
            for rng, rng_state in zip(rngs, states, strict=True):
                rng.bit_generator.state = rng_state

    def close(self) -> None:
        """Stop the rollout thread pool."""
        if self._rollout.rollout_ is not None:
            self._rollout.close()

    def __enter__(self) -> BatchedTransport:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
