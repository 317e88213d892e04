"""Acting with Q-networks: frame stacks (Fig. 3), joint actions, greedy policies, ``model.pt``.

``load_policy(path)`` is the documented entry point: it returns a :class:`QPolicy` whose
``policy(obs)`` maps the robots' frames ``(E, R, F)`` (eq. 5, F = 6, or the run's ``state``:
``rules.frame``) to actions ``(E, R)``.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

import numpy as np
import torch

from paper_repro import rules
from paper_repro.learn.networks import (
    PairPrior,
    QFunction,
    QNetwork,
    ResidualQNetwork,
    SupportedQNetwork,
    residual_network,
)

MODEL_FORMAT = "paper_repro.model/2"  # /2: a list of networks (IQL keeps one per robot)
PRIOR_WEIGHTS = "prior.q_single."  # a residual network's frozen Q_single weights, under its prior's name
PRIOR_FROM, PRIOR_DIGEST = "prior_from", "prior_sha256"  # a stored model naming them instead (run.store)


class FrameStack:
    """For each env, each robot's ``frames`` most recent frames of ``state`` (``rules.frame``; ``paper``:
    eq. 5), oldest first (Fig. 3: s_{t-2}, s_{t-1}, s_t). A new episode's older frames are its first frame
    repeated (``start_frames="repeat"``) or zeros (``"zeros"``)."""

    def __init__(
        self,
        num_envs: int,
        num_robots: int,
        frames: int,
        state: str = rules.DEFAULT_STATE,
        start_frames: str = rules.DEFAULT_START_FRAMES,
    ) -> None:
        self.frame_size = rules.frame_size(state)
        self.start_frames = rules.check_start_frames(start_frames)
        self.history = np.zeros((num_envs, num_robots, frames, self.frame_size), dtype=np.float32)

    def reset(self, obs: np.ndarray, mask: np.ndarray | None = None) -> None:
        """Start new episodes from ``obs (E, R, F)`` in the envs of ``mask`` (all when ``None``)."""
        mask = slice(None) if mask is None else np.asarray(mask, dtype=bool)
        first = np.asarray(obs, dtype=np.float32)[mask][:, :, None, :]
        if self.start_frames == "repeat":
            self.history[mask] = first
        else:
            stacks = np.zeros_like(self.history[mask])
            stacks[:, :, -1:] = first
            self.history[mask] = stacks

    def push(self, obs: np.ndarray) -> None:
        """Append the next frame ``(E, R, F)`` of every env."""
        self.history[:, :, :-1] = self.history[:, :, 1:]
        self.history[:, :, -1] = obs

    def joint(self) -> np.ndarray:
        """Q_multi / Q_single input ``(E, R * frames * F)``: the robots' stacks concatenated."""
        return self.history.reshape(len(self.history), -1).copy()

    def per_robot(self) -> np.ndarray:
        """Each robot's own stack ``(E, R, frames * F)`` (IQL)."""
        return self.history.reshape(*self.history.shape[:2], -1).copy()

    def state_dict(self) -> dict:
        return {"history": self.history.copy()}

    def load_state_dict(self, state: dict) -> None:
        self.history[...] = state["history"]


def joint_action_count(num_robots: int) -> int:
    """Size of the composite action space A = a^1 x a^2 (Sec. 5): 6 for one robot, 36 for two."""
    return rules.NUM_ACTIONS**num_robots


def decode_joint_actions(index: np.ndarray, num_robots: int) -> np.ndarray:
    """Joint action index ``a1 * 6 + a2`` (Fig. 3) -> per-robot actions ``(..., R)``."""
    return np.stack(np.unravel_index(np.asarray(index), (rules.NUM_ACTIONS,) * num_robots), axis=-1)


def encode_joint_actions(actions: np.ndarray) -> np.ndarray:
    """Per-robot actions ``(..., R)`` -> joint action index."""
    actions = np.asarray(actions)
    return np.ravel_multi_index(tuple(np.moveaxis(actions, -1, 0)), (rules.NUM_ACTIONS,) * actions.shape[-1])


def _q(net: QFunction, inputs: np.ndarray, device: torch.device | str) -> torch.Tensor:
    """Q(s, .) of a batch of inputs, without gradient."""
    with torch.no_grad():
        return net(torch.as_tensor(inputs, dtype=torch.float32, device=device))


def greedy(net: QFunction, inputs: np.ndarray, device: torch.device | str) -> np.ndarray:
    """argmax_a Q(s, a) for a batch of inputs (ties: the lowest action index)."""
    return _q(net, inputs, device).argmax(dim=-1).cpu().numpy()


def epsilon_greedy(
    nets: list[QFunction],
    frames: FrameStack,
    epsilon: np.ndarray,
    rng: np.random.Generator,
    device: torch.device | str,
) -> np.ndarray:
    """Epsilon-greedy actions ``(E, R)`` of every env (Algorithm 1 line 10, Algorithm 2 line 18).

    One network: Q over the joint action of all robots (Q_single for one robot, Q_multi for two), explored
    as a whole. One network per robot (IQL): each robot acts and explores on its own frames.
    """
    num_envs, num_robots = frames.history.shape[:2]
    if len(nets) == 1:
        explore = rng.random(num_envs) < epsilon
        random_actions = rng.integers(0, joint_action_count(num_robots), num_envs)
        index = np.where(explore, random_actions, greedy(nets[0], frames.joint(), device))
        return decode_joint_actions(index, num_robots)
    explore = rng.random((num_envs, num_robots)) < np.asarray(epsilon)[:, None]
    random_actions = rng.integers(0, rules.NUM_ACTIONS, (num_envs, num_robots))
    own = frames.per_robot()
    best = np.stack([greedy(net, own[:, k], device) for k, net in enumerate(nets)], axis=1)
    return np.where(explore, random_actions, best)


class QPolicy:
    """Greedy (or epsilon-greedy) policy of a trained run, keeping each env's frame history itself.

    ``policy(obs (E, R, F)) -> actions (E, R)``; ``policy.reset(mask)`` marks the envs that start a new
    episode, whose history is refilled from their next observation. ``nets``: one joint Q-network, or
    one per robot (IQL); ``state`` and ``start_frames``: the frames the networks were trained on
    (:class:`FrameStack`).
    """

    def __init__(
        self,
        nets: list[QFunction],
        num_robots: int,
        frames: int,
        epsilon: float = 0.0,
        seed: int = 0,
        device: torch.device | str = "cpu",
        state: str = rules.DEFAULT_STATE,
        start_frames: str = rules.DEFAULT_START_FRAMES,
    ) -> None:
        self.nets = [net.to(device).eval() for net in nets]
        self.num_robots = num_robots
        self.frames = frames
        self.state = rules.check_state(state)
        self.start_frames = rules.check_start_frames(start_frames)
        self.frame_size = rules.frame_size(state)
        self.epsilon = epsilon
        self.device = device
        self._rng = np.random.default_rng(seed)
        self._stack: FrameStack | None = None
        self._fresh = np.zeros(0, dtype=bool)

    def reset(self, mask: np.ndarray | None = None) -> None:
        """Clear the frame history of the envs in ``mask`` (all when ``None``)."""
        if mask is None:
            self._fresh[:] = True
        else:
            self._fresh |= np.asarray(mask, dtype=bool)

    def joint_frames(self) -> np.ndarray:
        """The joint frame stacks ``(E, R * frames * F)`` of the states the last call acted on: what a
        Q_multi of the same frame count reads (Fig. 3)."""
        if self._stack is None:
            raise ValueError("joint_frames: the policy has not acted yet")
        return self._stack.joint()

    def q_values(self) -> np.ndarray:
        """Q(s, .) of the states the last call acted on, ``(E, networks, actions)``: the joint network's
        on the joint frames, or each robot's network on the robot's own (IQL)."""
        if self._stack is None:
            raise ValueError("q_values: the policy has not acted yet")
        inputs = (
            [self._stack.joint()] if len(self.nets) == 1 else list(np.moveaxis(self._stack.per_robot(), 1, 0))
        )
        q = [_q(net, x, self.device).cpu().numpy() for net, x in zip(self.nets, inputs, strict=True)]
        return np.stack(q, axis=1)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float32)
        if obs.ndim != 3 or obs.shape[1:] != (self.num_robots, self.frame_size):
            raise ValueError(
                f"obs must have shape (E, {self.num_robots}, {self.frame_size}) (state {self.state!r}), "
                f"got {obs.shape}"
            )
        if self._stack is None or len(self._stack.history) != len(obs):
            self._stack = FrameStack(len(obs), self.num_robots, self.frames, self.state, self.start_frames)
            self._fresh = np.ones(len(obs), dtype=bool)
        self._stack.push(obs)
        self._stack.reset(obs, self._fresh)
        self._fresh[:] = False
        return epsilon_greedy(self.nets, self._stack, np.full(len(obs), self.epsilon), self._rng, self.device)


def save_model(path: Path, nets: list[QFunction], experiment: dict[str, Any], seed: int) -> None:
    """``model.pt``: the online networks' weights and the experiment they were trained with; a residual
    Q_multi's also the architecture of its prior (``prior``; the frozen Q_single's weights are among the
    network's)."""
    priors = [m for m in nets[0].modules() if isinstance(m, PairPrior)]
    torch.save(
        {
            "format": MODEL_FORMAT,
            "experiment": experiment,
            "seed": seed,
            "n_inputs": nets[0].n_inputs,
            "n_actions": nets[0].n_actions,
            "networks": [{k: v.detach().cpu() for k, v in net.state_dict().items()} for net in nets],
            **({"prior": priors[0].arch()} if priors else {}),
        },
        path,
    )


def model_path(run: str | Path) -> Path:
    """The ``model.pt`` of a run: ``run`` itself (a model file: ``model.pt``, ``model_best.pt``, ...), or the
    one in the run directory ``run``; ``FileNotFoundError`` when there is none."""
    path = Path(run)
    if path.is_dir():
        path = path / "model.pt"
    if not path.exists():
        raise FileNotFoundError(f"no trained model at {path} (expected a run directory with model.pt)")
    return path


def weights_digest(weights: dict[str, torch.Tensor]) -> str:
    """sha256 of a state dict: each tensor's name, dtype, shape and values, in name order."""
    digest = hashlib.sha256()
    for name in sorted(weights):
        tensor = weights[name].detach().cpu().contiguous()
        digest.update(f"{name} {tensor.dtype} {tuple(tensor.shape)};".encode())
        digest.update(tensor.numpy().tobytes())
    return digest.hexdigest()


def read_model_file(path: Path) -> dict[str, Any]:
    """The contents of a ``model.pt`` file as saved (clear errors if it is not one)."""
    try:
        stored = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises several types for a damaged file
        raise ValueError(f"{path} is not a readable model.pt: {exc}") from None
    if not isinstance(stored, dict) or stored.get("format") != MODEL_FORMAT:
        raise ValueError(f"{path} is not a paper_repro model (expected format {MODEL_FORMAT})")
    return stored


def prior_weights(q_single_model: Path) -> dict[str, torch.Tensor]:
    """The Q_single of a model file (its online network) under the names a residual network's prior
    gives it."""
    return {PRIOR_WEIGHTS + k: v for k, v in read_model_file(q_single_model)["networks"][0].items()}


def _with_prior_weights(stored: dict[str, Any], path: Path) -> dict[str, Any]:
    """A stored residual model that names the model file of its frozen Q_single (``prior_from``, relative
    to its own directory: paper_repro.run.store) instead of holding its weights: those weights put back
    into each network, checked against the digest stored with the name."""
    source = path.parent / stored[PRIOR_FROM]
    if not source.is_file():
        raise FileNotFoundError(
            f"{path}: the model file of its frozen Q_single, {source} (prior_from), is missing"
        )
    weights = prior_weights(source)
    if weights_digest(weights) != stored[PRIOR_DIGEST]:
        raise ValueError(
            f"{path}: {source} (prior_from) is not the Q_single it was trained on ({PRIOR_DIGEST} differs)"
        )
    whole = {k: v for k, v in stored.items() if k not in (PRIOR_FROM, PRIOR_DIGEST)}
    return {**whole, "networks": [{**net, **weights} for net in stored["networks"]]}


def load_model(path: str | Path) -> tuple[list[QFunction], dict[str, Any]]:
    """The networks and the stored file contents of a ``model.pt`` or of a run directory's (clear errors
    if it is not one); a stored residual model's frozen Q_single read from the file it names."""
    path = model_path(path)
    stored = read_model_file(path)
    if PRIOR_FROM in stored:
        stored = _with_prior_weights(stored, path)
    nets, experiment = [], stored["experiment"]
    shape = (stored["n_inputs"], stored["n_actions"], tuple(experiment["hidden"]))
    residual = experiment.get("residual_prior", "none") != "none"
    if residual != ("prior" in stored):
        held = "holds" if "prior" in stored else "lacks"
        kind = experiment.get("residual_prior")
        raise ValueError(f"{path}: the experiment's residual_prior is {kind!r} and the file {held} a prior")
    dueling, over = experiment.get("dueling", False), experiment.get("residual_over", "team")
    for weights in stored["networks"]:
        if residual:  # P + R, P rebuilt from its stored architecture and loaded with the weights
            prior = PairPrior.from_arch(stored["prior"])
            net = ResidualQNetwork(residual_network(*shape, dueling, over, prior.num_robots), prior)
        else:
            net = QNetwork(*shape, dueling)
        if experiment.get("bcq_threshold", 0.0) > 0.0:  # discrete BCQ: Q among the actions G supports
            net = SupportedQNetwork(net, QNetwork(*shape), experiment["bcq_threshold"])
        net.load_state_dict(weights)
        nets.append(net)
    return nets, stored


def load_policy(path: str | Path, epsilon: float = 0.0, seed: int = 0, device: str = "cpu") -> QPolicy:
    """The greedy policy of a trained run (``path``: its ``model.pt`` or the run directory), on the frames
    its experiment's ``state`` and ``start_frames`` say."""
    nets, stored = load_model(path)
    experiment = stored["experiment"]
    return QPolicy(
        nets, experiment["num_robots"], experiment["frames"], epsilon=epsilon, seed=seed, device=device,
        state=experiment["state"], start_frames=experiment["start_frames"],
    )  # fmt: skip
