"""The Gymnasium env, vector env and PettingZoo env: the field's API checks, equality of the vector env
with N single envs, the same episode from the same seed, stages, rendering."""

import json

import gymnasium
import numpy as np
import pandas as pd
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from pettingzoo.test import parallel_api_test

import paper_repro.envs  # noqa: F401  (registers the ids)
from paper_repro import rules
from paper_repro.envs import TransportEnv, TransportParallelEnv, TransportVectorEnv
from paper_repro.scene.settings import TWO_ROBOTS, SceneSettings


@pytest.mark.parametrize(
    ("num_robots", "kwargs"), [(1, {}), (2, {}), (2, {"joint_action": "multi_discrete"})]
)
def test_gymnasium_env_checker_passes(num_robots, kwargs):
    env = TransportEnv(SceneSettings(num_robots=num_robots, max_steps=20), **kwargs, render_mode="rgb_array")
    check_env(env, skip_render_check=False)
    obs, info = env.reset(seed=0)
    frames = num_robots * 3 * 6
    assert obs.shape == (frames,) and env.observation_space.contains(obs)
    assert set(info) >= {"robot_poses", "pallet_pose"}
    image = env.render()
    assert (
        image.dtype == np.uint8
        and image.shape == (248, 308, 3)
        and len(np.unique(image.reshape(-1, 3), axis=0)) >= 4
    )
    wanted = {1: 6, 2: 36}[num_robots] if "joint_action" not in kwargs else None
    if wanted is not None:
        assert env.action_space.n == wanted
    else:
        assert list(env.action_space.nvec) == [6, 6]


def test_registered_ids_make_and_make_vec():
    env = gymnasium.make("paper_repro/Transport-v0", settings=SceneSettings(max_steps=10))
    assert env.action_space.n == 6 and env.unwrapped._core.sim.settings == SceneSettings(max_steps=10)
    two = gymnasium.make("paper_repro/TwoRobotTransport-v0")
    assert two.action_space.n == 36 and two.observation_space.shape == (36,)
    assert two.unwrapped._core.sim.settings == TWO_ROBOTS  # the heavy pallet of Sec. 7.3
    vec = gymnasium.make_vec("paper_repro/Transport-v0", num_envs=4, vectorization_mode="vector_entry_point")
    obs, _ = vec.reset(seed=1)
    assert obs.shape == (4, 18) and isinstance(vec.unwrapped, TransportVectorEnv)
    for e in (env, two, vec):
        e.close()


def test_vector_env_equals_n_single_envs_step_for_step():
    """TransportVectorEnv against Gymnasium's own SyncVectorEnv of TransportEnvs (next-step autoreset),
    with eq. 8 noise and T = 6 so that episodes end and restart inside the comparison."""
    settings = SceneSettings(num_robots=2, max_steps=6, action_noise=0.5)
    ours = TransportVectorEnv(3, settings)
    theirs = SyncVectorEnv([lambda: TransportEnv(settings)] * 3, autoreset_mode=AutoresetMode.NEXT_STEP)
    obs_a, _ = ours.reset(seed=7, options={"stage": 2})
    obs_b, _ = theirs.reset(seed=7, options={"stage": 2})
    np.testing.assert_array_equal(obs_a, obs_b)
    rng = np.random.default_rng(0)
    for _ in range(20):
        actions = rng.integers(0, 36, 3)
        a, b = ours.step(actions), theirs.step(actions)
        for x, y in zip(a[:4], b[:4], strict=True):
            np.testing.assert_array_equal(x, y)
    assert ours.single_action_space == theirs.single_action_space


def test_the_same_seed_gives_the_same_episode():
    env = TransportEnv(SceneSettings(num_robots=1, max_steps=30))
    runs = []
    for seed in (3, 3, 4):
        obs, _ = env.reset(seed=seed)
        trace = [obs]
        for t in range(30):
            obs, reward, terminated, truncated, _ = env.step(t % 6)
            trace.append(obs)
            if terminated or truncated:
                break
        runs.append(np.array(trace))
    np.testing.assert_array_equal(runs[0], runs[1])
    assert runs[0].shape != runs[2].shape or not np.array_equal(runs[0], runs[2])


def test_stage_option_spawns_in_the_stage_region():
    env = TransportEnv(SceneSettings(num_robots=1))
    region = rules.region(1)  # [x_min, x_max, y_min, y_max] of stage 1
    for seed in range(5):
        _, info = env.reset(seed=seed, options={"stage": 1})
        x, y = info["pallet_pose"][:2]
        assert region[0] <= x <= region[1] and region[2] <= y <= region[3]


def test_pettingzoo_parallel_api_and_team_reward():
    env = TransportParallelEnv(TWO_ROBOTS.replace(max_steps=15), render_mode="rgb_array")
    parallel_api_test(env, num_cycles=40)
    observations, _ = env.reset(seed=0)
    assert set(observations) == {"robot_0", "robot_1"} and observations["robot_0"].shape == (18,)
    np.testing.assert_array_equal(
        env.state(), np.concatenate([observations["robot_0"], observations["robot_1"]])
    )
    _, rewards, *_ = env.step({"robot_0": 0, "robot_1": 0})
    assert rewards["robot_0"] == rewards["robot_1"]
    assert env.render().shape == (248, 308, 3)


def test_bad_arguments_name_themselves():
    with pytest.raises(ValueError, match="joint_action"):
        TransportEnv(SceneSettings(num_robots=2), joint_action="pairs")
    with pytest.raises(ValueError, match="frames"):
        TransportEnv(frames=0)
    with pytest.raises(ValueError, match="render_mode"):
        TransportEnv(render_mode="human")
    with pytest.raises(ValueError, match="seed must be"):
        TransportVectorEnv(2).reset(seed=[1, 2, 3])
    with pytest.raises(ValueError, match="settings.num_robots must be 2"):
        TransportParallelEnv(SceneSettings())
    with pytest.raises(TypeError, match="settings must be a SceneSettings"):
        TransportEnv(2)


def test_stable_baselines3_dqn_runs_on_the_task(tmp_path):
    """Compatibility, not results: SB3's env checker on TransportEnv, and the crosscheck command for a
    few hundred steps (L gradient steps per finished episode; SB3's network read back as ours)."""
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    from paper_repro.config import load_experiment
    from paper_repro.learn.policy import load_model
    from paper_repro.run.crosscheck import crosscheck

    sb3_check_env(TransportEnv(SceneSettings(max_steps=20)), warn=True)
    changes = {"episodes": 8, "max_steps": 30, "iterations": 5, "num_envs": 2, "batch_size": 32}
    experiment = load_experiment("config/extensions.yaml", "single_region", changes)
    summary = crosscheck(experiment, 0, tmp_path / "sb3", eval_episodes=2)
    timing = json.loads((tmp_path / "sb3" / "timing.json").read_text())
    assert timing["gradient_steps"] == 8 * 5 and timing["episodes"] >= 8
    episodes = pd.read_csv(tmp_path / "sb3" / "episodes.csv")
    assert set(range(8)) <= set(episodes["episode"]) and list(
        episodes.sort_values("episode")["stage"][:8]
    ) == [1, 1, 2, 2, 3, 3, 4, 4]
    assert summary["episodes"] == 2 and (tmp_path / "sb3" / "eval_noise0.json").exists()
    (net,), stored = load_model(tmp_path / "sb3" / "model.pt")
    assert stored["experiment"]["name"] == "single_region_sb3"
    assert net.n_inputs == 3 * rules.frame_size(experiment.state)
    assert [layer.out_features for layer in net.layers[:-1]] == list(experiment.hidden)


def test_sb3_q_network_reads_back_as_ours():
    import torch
    from stable_baselines3 import DQN

    from paper_repro.config import load_experiment
    from paper_repro.run.crosscheck import StagedVecEnv, to_q_network

    experiment = load_experiment("config/extensions.yaml", "single_region", {"num_envs": 2, "max_steps": 10})
    env = StagedVecEnv(experiment, seed=0)
    net_arch = list(experiment.hidden)
    model = DQN("MlpPolicy", env, buffer_size=100, policy_kwargs={"net_arch": net_arch}, device="cpu")
    obs = torch.as_tensor(env.reset())
    with torch.no_grad():
        torch.testing.assert_close(to_q_network(model, experiment)(obs), model.q_net(obs))
    env.close()
