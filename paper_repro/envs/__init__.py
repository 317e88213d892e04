"""The paper's task behind the field's own interfaces (over the batched simulator of the scene):

* :class:`TransportEnv` (``gymnasium.Env``), registered as ``paper_repro/Transport-v0`` (one robot, the
  light pallet) and ``paper_repro/TwoRobotTransport-v0`` (two robots, the heavy pallet, 36 joint actions);
* :class:`TransportVectorEnv` (``gymnasium.vector.VectorEnv``, next-step autoreset), what
  ``gymnasium.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")`` builds;
* :class:`TransportParallelEnv` (PettingZoo ``ParallelEnv``): one agent per robot.

    import gymnasium
    import paper_repro.envs  # registers the ids

    env = gymnasium.make("paper_repro/Transport-v0")
    obs, info = env.reset(seed=0, options={"stage": 1})  # region-growing stage 1 of 4
    noisy = gymnasium.make("paper_repro/Transport-v0", settings=SceneSettings(action_noise=0.5))
"""

from gymnasium.envs.registration import register

from paper_repro.envs.multiagent import TransportParallelEnv
from paper_repro.envs.transport import TransportEnv, TransportVectorEnv
from paper_repro.scene.settings import TWO_ROBOTS, SceneSettings

__all__ = ["SceneSettings", "TransportEnv", "TransportParallelEnv", "TransportVectorEnv"]

register(
    id="paper_repro/Transport-v0",
    entry_point="paper_repro.envs.transport:TransportEnv",
    vector_entry_point="paper_repro.envs.transport:TransportVectorEnv",
    max_episode_steps=None,  # T is the env's own truncation (max_steps)
    kwargs={"settings": SceneSettings()},
)
register(
    id="paper_repro/TwoRobotTransport-v0",
    entry_point="paper_repro.envs.transport:TransportEnv",
    vector_entry_point="paper_repro.envs.transport:TransportVectorEnv",
    max_episode_steps=None,
    kwargs={"settings": TWO_ROBOTS},
)
