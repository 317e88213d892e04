"""Two robots: policy reuse (Algorithm 2), IQL, their errors; short runs only."""

import json
import math
import os
import shutil

import numpy as np
import pandas as pd
import pytest
import torch

import paper_repro
import paper_repro.__main__
from paper_repro.config import load_experiment
from paper_repro.learn.dqn import DQNTraining
from paper_repro.learn.networks import ResidualQNetwork, SupportedQNetwork, supported_actions
from paper_repro.learn.policy import encode_joint_actions, epsilon_greedy, greedy, load_model, save_model
from paper_repro.rules import frame_size
from paper_repro.run.evaluate import evaluate_run
from paper_repro.run.store import store_run
from paper_repro.run.train import load_q_single, stored_path, train

TINY = {"max_steps": 20, "iterations": 10, "num_envs": 2, "batch_size": 16, "eval_episodes": 2}


def _tiny(name, **changes):
    changes = {**TINY, "episodes": 6, "eval_every": 6, **changes}
    return load_experiment("config/extensions.yaml", name, changes)


FRAME = frame_size(_tiny("multi_dqn").state)  # one robot's frame in the calibrated default


@pytest.fixture(scope="module")
def single_run(tmp_path_factory):
    """A tiny single_region run, the source of Q_single."""
    out = tmp_path_factory.mktemp("single")
    return train(_tiny("single_region", episodes=4), seed=0, out_dir=out, device="cpu", quiet=True, nthread=1)


def test_reuse_run_logs_psi_falling_from_one_to_zero(single_run, tmp_path):
    run = train(
        _tiny("multi_region_reuse"), 0, tmp_path / "reuse", device="cpu", quiet=True, reuse_from=single_run
    )
    episodes = pd.read_csv(run / "episodes.csv").sort_values("episode")
    np.testing.assert_allclose(episodes["psi"], np.linspace(1.0, 0.0, 6))
    (net,), stored = load_model(run)
    assert (net.layers[0].in_features, net.layers[-1].out_features) == (2 * 3 * FRAME, 36)
    assert stored["experiment"]["policy_reuse"]
    summary = evaluate_run(run, episodes=4)
    assert summary["episodes"] == 4
    assert json.loads((run / "config.json").read_text())["reuse_from"] == stored_path(single_run)


def test_with_psi_one_both_robots_act_by_q_single_on_their_own_frame(single_run):
    experiment = _tiny("multi_reuse")
    q_single = load_q_single(single_run, experiment)
    training = DQNTraining(experiment, seed=0, q_single=q_single)
    training.start_episodes()
    own_frames = training.frames.history[:, :, -q_single[1] :].reshape(4, -1)
    expected = greedy(q_single[0], own_frames, "cpu").reshape(2, 2)
    actions, demonstration = training.act(np.zeros(2), np.ones(2))
    np.testing.assert_array_equal(actions, expected)
    assert demonstration.all()
    # With psi 0 the actions are Q_multi's (epsilon 0: greedy over the 36 joint actions).
    rng_state = training.act_rng.bit_generator.state
    actions, demonstration = training.act(np.zeros(2), np.zeros(2))
    assert not demonstration.any()
    training.act_rng.bit_generator.state = rng_state
    joint = epsilon_greedy(training.acting_networks, training.frames, np.zeros(2), training.act_rng, "cpu")
    np.testing.assert_array_equal(actions, joint)
    index = greedy(training.acting_networks[0], training.frames.joint(), "cpu")
    np.testing.assert_array_equal(encode_joint_actions(actions), index)


def test_reuse_epsilon_explores_each_robot_in_the_q_single_branch(single_run):
    experiment = _tiny("multi_reuse", num_envs=64, reuse_epsilon=1.0)
    q_single = load_q_single(single_run, experiment)
    training = DQNTraining(experiment, seed=0, q_single=q_single)
    training.start_episodes()
    own_frames = training.frames.history[:, :, -q_single[1] :].reshape(128, -1)
    greedy_actions = greedy(q_single[0], own_frames, "cpu").reshape(64, 2)
    actions, demonstration = training.act(np.zeros(64), np.ones(64))
    # Every robot draws uniformly: about 5/6 of them differ from Q_single's greedy action.
    assert 0.7 < (actions != greedy_actions).mean() < 0.95
    assert set(np.unique(actions)) == set(range(6))
    assert not demonstration.any()  # a random action is nobody's demonstration (epsilon 1: every robot)


def test_reuse_choice_episode_keeps_one_driver_for_a_whole_episode(single_run):
    experiment = _tiny("multi_reuse", num_envs=64, reuse_choice="episode")
    q_single = load_q_single(single_run, experiment)
    training = DQNTraining(experiment, seed=0, q_single=q_single)
    training.start_episodes()  # episodes 0-5 (psi 1.0 ... 0.0) in envs 0-5, the other envs idle
    drivers = training.env_single.copy()
    assert drivers[0] and not drivers[5]  # psi 1 always draws Q_single, psi 0 never
    for _ in range(3):  # the same driver at every step of the episode, whatever psi says now
        own = training.frames.history[:, :, -q_single[1] :].reshape(128, -1)
        by_single = greedy(q_single[0], own, "cpu").reshape(64, 2)
        actions, demonstration = training.act(np.zeros(64), np.full(64, 0.5))
        np.testing.assert_array_equal(demonstration, drivers)
        np.testing.assert_array_equal(actions[drivers], by_single[drivers])
        training.step()
    assert np.array_equal(training.env_single, drivers)


def test_jump_start_lets_q_single_drive_the_first_psi_t_steps(single_run):
    """reuse_choice jump_start (JSRL): in an episode of psi 0.5 and T = 20 the pair of Q_single drives
    steps 0-9 and Q_multi steps 10-19, no coin drawn; psi 1 is Q_single throughout, psi 0 Q_multi."""
    experiment = _tiny("multi_reuse", num_envs=3, reuse_choice="jump_start")
    q_single, frames = load_q_single(single_run, experiment)
    training = DQNTraining(experiment, seed=0, q_single=(q_single, frames))
    training.start_episodes()
    psi = np.array([0.5, 1.0, 0.0])
    for step in range(20):
        own = training.frames.history[:, :, -frames:].reshape(6, -1)
        by_single = greedy(q_single, own, "cpu").reshape(3, 2)
        rng_state = training.act_rng.bit_generator.state
        actions, demonstration = training.act(np.zeros(3), psi)
        np.testing.assert_array_equal(demonstration, [step < 10, True, False])
        np.testing.assert_array_equal(actions[demonstration], by_single[demonstration])
        training.act_rng.bit_generator.state = rng_state  # only epsilon_greedy drew (epsilon 0: greedy)
        by_multi = epsilon_greedy(
            training.acting_networks, training.frames, np.zeros(3), training.act_rng, "cpu"
        )
        np.testing.assert_array_equal(actions[~demonstration], by_multi[~demonstration])
        obs, *_ = training.sim.step(actions)
        training.frames.push(obs)
        training.stats.steps += 1


def test_kickstarting_is_annealed_by_psi_and_needs_the_pair(single_run, tmp_path):
    """kickstart_weight: the learner gets the pair (kind sum) as its teacher, and its term is weighted by
    the psi of the episodes finished so far (1 at the first update, 0 after the last episode)."""
    experiment = _tiny("multi_region_reuse_kickstart", episodes=6)
    q_single, frames = load_q_single(single_run, experiment)
    training = DQNTraining(experiment, seed=0, q_single=(q_single, frames))
    (learner,) = training.learners
    assert learner.teacher.kind == "sum" and learner.prior is None
    scales = []
    training.start_episodes()
    while not training.done:
        finished = training.finished
        training.step()
        if training.finished > finished:  # psi(k) = 1 - k / 5 of the last episode k finished
            scales.append((learner.kickstart_scale, training.schedule.psi(training.finished - 1)))
    assert [scale for scale, _ in scales] == pytest.approx([psi for _, psi in scales])
    assert scales[-1][0] == 0.0 and len(scales) >= 3
    with pytest.raises(ValueError, match="kickstart_weight needs policy reuse"):
        DQNTraining(_tiny("multi_region", kickstart_weight=1.0), seed=0)


def test_demonstrations_are_the_transitions_whose_joint_action_q_single_chose(single_run):
    """Stored with the demonstration flag: exactly the rows whose joint action is Q_single's greedy one on
    each robot's own frames of s (one-step returns: the row's s is the step's)."""
    experiment = _tiny("multi_reuse", num_envs=8, episodes=16, n_step=1)
    q_single, frames = load_q_single(single_run, experiment)
    training = DQNTraining(experiment, seed=0, q_single=(q_single, frames))
    training.start_episodes()
    for _ in range(15):
        training.step()
    obs, actions, *_, demonstration = training.replays[0].contents()
    assert 0.2 < demonstration.mean() < 1.0  # psi falls from 1 over the 16 episodes
    own = obs.reshape(len(obs), 2, experiment.frames, FRAME)[:, :, -frames:].reshape(2 * len(obs), -1)
    by_single = encode_joint_actions(greedy(q_single, own, "cpu").reshape(len(obs), 2))
    assert (actions[demonstration] == by_single[demonstration]).all()
    plain = DQNTraining(_tiny("multi_dqn", num_envs=8, n_step=1), seed=0)
    plain.start_episodes()
    plain.step()
    assert not plain.replays[0].contents()[-1].any()  # no Q_single, no demonstration


def test_init_from_q_single_fits_the_sum_of_both_robots_q_single(single_run):
    """q_single_init_steps: before the first update Q_multi(S, a1 * 6 + a2) approaches Q_single(s1, a1) +
    Q_single(s2, a2) on the stored states; without policy reuse the key is an error."""
    experiment = _tiny("multi_region_reuse_init", num_envs=4, q_single_init_steps=300)
    q_single, frames = load_q_single(single_run, experiment)
    training = DQNTraining(experiment, seed=0, q_single=(q_single, frames))
    training.start_episodes()
    for _ in range(10):
        training.step()
    obs = torch.from_numpy(training.replays[0].contents()[0])
    own = obs.view(len(obs), 2, experiment.frames, FRAME)[:, :, -frames:]
    with torch.no_grad():
        q1, q2 = q_single(own[:, 0].flatten(1)), q_single(own[:, 1].flatten(1))
    wanted = torch.stack([q1[:, a1] + q2[:, a2] for a1 in range(6) for a2 in range(6)], dim=1)
    learner = training.learners[0]
    before = torch.nn.functional.mse_loss(learner.q_values(obs), wanted).item()
    training._init_from_q_single()
    after = torch.nn.functional.mse_loss(learner.q_values(obs), wanted).item()
    assert after < before / 10
    with pytest.raises(ValueError, match="q_single_init_steps"):
        DQNTraining(_tiny("multi_region", q_single_init_steps=10), seed=0)


def test_bcq_acts_and_is_stored_among_the_supported_actions(single_run, tmp_path):
    """Discrete BCQ's policy: the greedy joint action is the best Q among the actions G supports, in
    training and in model.pt; the evaluation reads it back."""
    run = train(
        _tiny("multi_region_reuse_bcq"), 0, tmp_path / "bcq", device="cpu", quiet=True, reuse_from=single_run
    )
    (net,), stored = load_model(run)
    assert isinstance(net, SupportedQNetwork) and stored["experiment"]["bcq_threshold"] == 0.3
    obs = torch.randn(64, net.n_inputs, generator=torch.Generator().manual_seed(0))
    with torch.no_grad():
        supported = supported_actions(net.g, obs, 0.3)
        q, restricted = net.q(obs), net(obs)
    assert supported.any(dim=1).all() and torch.equal(restricted.isfinite(), supported)
    assert torch.equal(restricted.argmax(dim=1), q.masked_fill(~supported, -math.inf).argmax(dim=1))
    summary = evaluate_run(run, episodes=4)
    assert summary["episodes"] == 4 and math.isfinite(summary["q_statistics"]["q_best_mean"])


def test_a_residual_q_multi_starts_as_the_pair_of_q_single(single_run, tmp_path):
    """Q_multi = P + R with R = 0 at the start: on every state of some steps the greedy joint action is
    Q_single's on each robot's own frames, and so is the evaluation of the untrained network, episode by
    episode, against the q_single_each baseline (the same test starts, heavy pallet)."""
    experiment = _tiny("multi_region_reuse_residual", num_envs=32)
    q_single, frames = load_q_single(single_run, experiment)
    training = DQNTraining(experiment, seed=0, q_single=(q_single, frames))
    training.start_episodes()
    (policy,) = training.acting_networks
    assert isinstance(policy, ResidualQNetwork) and policy.prior.kind == "advantages"
    for _ in range(10):
        own = training.frames.history[:, :, -frames:].reshape(64, -1)
        by_pair = encode_joint_actions(greedy(q_single, own, "cpu").reshape(32, 2))
        np.testing.assert_array_equal(greedy(policy, training.frames.joint(), "cpu"), by_pair)
        training.step()  # epsilon and psi of the first episodes: random and Q_single's actions
    assert training.updates == 0  # no episode of 20 steps has ended: R is still zero
    obs, *_, next_obs, _, _, values, next_values = training.replays[0].contents()
    assert len(obs) > 30  # the memory keeps Q_single of both robots for each row's s and s'
    for x, v in ((obs, values), (next_obs, next_values)):
        np.testing.assert_allclose(
            v, policy.prior.robot_values(torch.from_numpy(x)).numpy(), rtol=1e-6, atol=1e-7
        )
    save_model(tmp_path / "model.pt", training.acting_networks, experiment.to_dict(), 0)
    (loaded,), _ = load_model(tmp_path / "model.pt")
    assert isinstance(loaded, ResidualQNetwork)
    obs = torch.from_numpy(training.frames.joint())
    with torch.no_grad():
        assert torch.equal(loaded(obs), policy(obs))
    residual = evaluate_run(tmp_path / "model.pt", episodes=4, out=tmp_path / "residual.json")
    pair = evaluate_run(single_run, episodes=4, pallet_mass=0.3, num_robots=2, out=tmp_path / "pair.json")
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "residual.csv"), pd.read_csv(tmp_path / "pair.csv"))
    assert residual["success_rate"] == pair["success_rate"]


def test_a_stored_residual_q_multi_names_its_frozen_q_single_instead_of_holding_it(
    single_run, tmp_path, capsys
):
    """`store`: a residual model's frozen Q_single is named (its model file, relative to the stored model,
    with the weights' digest), not stored again; the stored model loads to the same networks; a Q_single
    that is not the one it was trained on, missing or another one named by --prior-from, is an error."""
    run = train(
        _tiny("multi_region_reuse_residual_l2"), 0, tmp_path / "run", device="cpu", quiet=True, nthread=1,
        reuse_from=single_run,
    )  # fmt: skip
    dest = tmp_path / "stored" / "seed0"
    assert paper_repro.__main__.main(["store", str(run), str(dest)]) == 0
    reference = os.path.relpath(single_run / "model.pt", dest)
    assert f"model_last.pt: its frozen Q_single read from {reference}" in capsys.readouterr().out
    stored = torch.load(dest / "model_last.pt", weights_only=True)
    assert stored["prior_from"] == reference
    assert not any(k.startswith("prior.") for k in stored["networks"][0])
    assert (dest / "model_last.pt").stat().st_size < (run / "model_last.pt").stat().st_size / 2
    for name in ("model_last.pt", "model_best.pt"):
        (net,), _ = load_model(run / name)
        (back,), _ = load_model(dest / name)
        assert net.state_dict().keys() == back.state_dict().keys()
        pairs = zip(net.state_dict().values(), back.state_dict().values(), strict=True)
        assert all(torch.equal(a, b) for a, b in pairs)
    assert evaluate_run(dest, episodes=2)["episodes"] == 2
    assert paper_repro.__main__.main(["store", str(run), str(dest)]) == 0  # the same bytes again
    other = train(
        _tiny("single_region", episodes=4), 1, tmp_path / "other", device="cpu", quiet=True, nthread=1
    )
    with pytest.raises(ValueError, match="its frozen Q_single is not the one of"):
        store_run(run, tmp_path / "elsewhere", prior_from=other)
    assert not (tmp_path / "elsewhere").exists()
    moved = tmp_path / "a" / "b" / "seed0"  # one level deeper: prior_from names a file in tmp_path
    shutil.copytree(dest, moved, symlinks=True)
    with pytest.raises(FileNotFoundError, match="the model file of its frozen Q_single, .* is missing"):
        load_model(moved)
    impostor = (moved / stored["prior_from"]).resolve()
    assert impostor.is_relative_to(tmp_path)
    impostor.parent.mkdir()
    shutil.copy(other / "model.pt", impostor)
    with pytest.raises(ValueError, match="is not the Q_single it was trained on"):
        load_model(moved)


def test_a_residual_q_multi_names_what_it_needs(single_run):
    with pytest.raises(ValueError, match="residual_prior needs policy reuse"):
        DQNTraining(_tiny("multi_region", residual_prior="sum"), seed=0)
    experiment = _tiny("multi_region_reuse_residual", learner="iql")
    with pytest.raises(ValueError, match="residual_prior needs policy reuse and the joint Q_multi"):
        DQNTraining(experiment, seed=0, q_single=load_q_single(single_run, experiment))
    experiment = _tiny("multi_region_reuse_residual", q_single_init_steps=5)
    with pytest.raises(ValueError, match="takes no q_single_init_steps"):
        DQNTraining(experiment, seed=0, q_single=load_q_single(single_run, experiment))
    with pytest.raises(ValueError, match="residual_l2 needs the prior"):
        DQNTraining(_tiny("multi_region", residual_l2=1.0), seed=0)


def test_conservative_experiments_add_the_cql_term_to_the_learner(single_run):
    experiment = _tiny("multi_region_reuse_conservative")
    assert experiment.policy_reuse and experiment.conservative_alpha == 1.0
    training = DQNTraining(experiment, seed=0, q_single=load_q_single(single_run, experiment))
    assert training.learners[0].settings.conservative_alpha == 1.0
    assert _tiny("multi_region_reuse").conservative_alpha == 0.0  # the paper's experiments: eq. 4 alone


@pytest.mark.parametrize(
    ("name", "changes"),
    [
        ("multi_region_reuse", {}),
        ("multi_iql", {}),
        ("multi_region_reuse_bcq", {"demo_margin_weight": 1.0, "q_single_init_steps": 5}),
        ("multi_region_reuse_residual_l2", {"demo_margin_weight": 1.0}),
    ],
)
def test_an_interrupted_multi_run_resumes_to_the_same_result(single_run, tmp_path, name, changes):
    # Q_single's coins (Algorithm 2), IQL's two learners, BCQ's behaviour network are in the checkpoint.
    reuse = single_run if "reuse" in name else None
    experiment = _tiny(name, episodes=8, checkpoint_every=3, **changes)
    run = train(
        experiment, 0, tmp_path / "run", device="cpu", quiet=True, nthread=1, reuse_from=reuse,
        keep_checkpoint=True,
    )  # fmt: skip
    finished = {f: (run / f).read_bytes() for f in ("episodes.csv", "updates.csv", "evals.csv")}
    weights = [p.detach().clone() for net in load_model(run)[0] for p in net.parameters()]
    (run / "model.pt").unlink()  # as if killed after the checkpoint at episode 6
    train(experiment, 0, run, device="cpu", quiet=True, nthread=1, reuse_from=reuse)
    assert f"resume {name} seed 0 at episode 6" in (run / "train.log").read_text()
    assert {f: (run / f).read_bytes() for f in finished} == finished
    resumed = [p for net in load_model(run)[0] for p in net.parameters()]
    assert all(torch.equal(a, b) for a, b in zip(weights, resumed, strict=True))


def test_reuse_errors_name_the_problem(single_run, tmp_path):
    with pytest.raises(ValueError, match="give --reuse-from"):
        train(_tiny("multi_reuse"), 0, tmp_path / "a", device="cpu", quiet=True)
    with pytest.raises(ValueError, match="does not use policy reuse"):
        train(_tiny("multi_dqn"), 0, tmp_path / "b", device="cpu", quiet=True, reuse_from=single_run)
    with pytest.raises(ValueError, match="no trained model"):
        train(_tiny("multi_reuse"), 0, tmp_path / "c", device="cpu", quiet=True, reuse_from=tmp_path / "none")
    with pytest.raises(ValueError, match="control_period"):
        train(
            _tiny("multi_reuse", control_period=0.4), 0, tmp_path / "d", device="cpu", reuse_from=single_run
        )
    multi = train(_tiny("multi_dqn", episodes=2), 0, tmp_path / "m", device="cpu", quiet=True, nthread=1)
    with pytest.raises(ValueError, match="2-robot model"):
        train(_tiny("multi_reuse"), 0, tmp_path / "e", device="cpu", quiet=True, reuse_from=multi)


def test_iql_keeps_one_network_per_robot(tmp_path):
    run = train(_tiny("multi_iql"), 0, tmp_path / "iql", device="cpu", quiet=True, nthread=1)
    nets, stored = load_model(run)
    assert len(nets) == 2 and stored["experiment"]["learner"] == "iql"
    assert all((n.layers[0].in_features, n.layers[-1].out_features) == (3 * FRAME, 6) for n in nets)
    assert not torch.equal(nets[0].layers[0].weight, nets[1].layers[0].weight)
    policy = paper_repro.load_policy(run)
    obs = np.random.default_rng(0).normal(size=(3, 2, FRAME))
    actions = policy(obs)
    assert actions.shape == (3, 2)
    # Each robot's action is its own network's greedy choice on its own frames.
    own = np.repeat(obs[:, :, None, :], 3, axis=2).reshape(3, 2, 3 * FRAME)
    for k in range(2):
        np.testing.assert_array_equal(actions[:, k], greedy(nets[k], own[:, k], "cpu"))
    joint = own.reshape(3, 6 * FRAME).astype(np.float32)  # what a Q_multi of 3 frames reads
    np.testing.assert_array_equal(policy.joint_frames(), joint)
    again = train(_tiny("multi_iql"), 0, tmp_path / "iql2", device="cpu", quiet=True, nthread=1)
    assert (again / "episodes.csv").read_bytes() == (run / "episodes.csv").read_bytes()


def test_q_single_on_each_robot_acts_by_q_single_on_each_robots_own_frames(single_run, tmp_path):
    """The Table 4 baseline (``evaluate --robots 2``): no Q_multi, each robot greedy by Q_single."""
    from paper_repro.run.evaluate import evaluation_setup

    setup = evaluation_setup(single_run, 4, pallet_mass=0.3, num_robots=2)
    experiment, policy, starts = setup.experiment, setup.policy, setup.starts
    assert (setup.scene.num_robots, setup.scene.pallet_mass) == (2, 0.3)
    assert (experiment.num_robots, experiment.pallet_mass) == (1, 0.1)  # what Q_single was trained on
    assert starts[0].shape == (4, 2, 3)
    (q_single,), _ = load_model(single_run)
    obs = np.random.default_rng(0).normal(size=(4, 2, FRAME)).astype(np.float32)
    frames = np.repeat(obs[:, :, None, :], experiment.frames, axis=2)  # a new episode repeats its frame
    expected = np.stack([greedy(q_single, frames[:, k].reshape(4, -1), "cpu") for k in range(2)], axis=1)
    np.testing.assert_array_equal(policy(obs), expected)
    summary = evaluate_run(
        single_run, episodes=4, pallet_mass=0.3, num_robots=2, name="q_single_each", out=tmp_path / "e.json"
    )
    keys = ("evaluation", "experiment", "num_robots", "pallet_mass", "floor_friction")
    assert {k: summary[k] for k in keys} == {
        "evaluation": "q_single_each", "experiment": "single_region", "num_robots": 2, "pallet_mass": 0.3,
        "floor_friction": experiment.floor_friction,
    }  # fmt: skip
    assert (tmp_path / "e.csv").exists()


def test_evaluation_overrides_name_what_is_wrong(single_run, tmp_path):
    from paper_repro.run.evaluate import evaluation_setup

    with pytest.raises(
        ValueError, match="pallet_mass must be one of 0.1 .light., 0.3 .heavy., 0.6 .3-robot., 1.0 .4-robot."
    ):
        evaluation_setup(single_run, 4, pallet_mass=0.2)
    with pytest.raises(ValueError, match="num_robots must be one of"):
        evaluation_setup(single_run, 4, num_robots=5)
    with pytest.raises(ValueError, match="floor_friction must be one of"):
        evaluation_setup(single_run, 4, floor_friction="square")
    axes = evaluation_setup(single_run, 4, floor_friction="axes")  # trained on the calibrated isotropic floor
    assert (axes.scene.floor_friction, axes.experiment.floor_friction) == ("axes", "isotropic")
    multi = train(_tiny("multi_dqn", episodes=2), 0, tmp_path / "m", device="cpu", quiet=True, nthread=1)
    with pytest.raises(ValueError, match="num_robots=1: .* is a 2-robot run"):
        evaluation_setup(multi, 4, num_robots=1)
    assert evaluation_setup(multi, 4, num_robots=2).scene.num_robots == 2  # its own count is fine
