"""Benchmark of the DQN update on the workflow's own networks, each against its matmul floor and the
reference update, measured side by side in one run.

The networks are those the workflow trains, read from its config (``config/extensions.yaml`` through
``paper_repro.config`` and its tables, ``paper_repro.workflow_tables``): Q_multi of the paper's method
(Table 5's, ``multi_region_reuse``: 72 inputs, 2 x 64, 36 joint actions) and of each remedy (today
``multi_region_reuse_residual_centred_l2``: the same shape, a residual P + R with its centred L2 term),
the Q_single they reuse (their ``q_single_source``, ``single_region``: 36 inputs, 3 x 256, 6 actions),
IQL's per-robot network (Table 4's ``multi_iql``: 36 inputs, 2 x 64, 6 actions) and the networks of the
runs of three and four robots (config ``many_robots.experiments``: the residual over pairs of robots, a
72-64-64-36 network on each of the 3 or 6 pairs, VDN's 36-64-64-6 on each robot, IQL's, the joint
Q_multi of 216 outputs: how one update grows with the number of robots), each with its own
learner keys (Huber loss, double DQN, clipping, n-step targets, the remedy's terms) and batch size; a
network whose shape and update repeat one before it is timed once (a weight, a rate or a clipping
norm counts only as on or off: its value changes no product and no term the update computes).

Each update runs as the workflow runs it: ``learn.dqn.make_learners`` builds the experiment's learners
(``update: fast``; the same learners with ``update: reference`` for the reference update), and every
update gets one batch sampled once from a ``ReplayMemory`` of random transitions (the tensors the loop
feeds: bool terminals and demonstrations and, for a residual Q_multi, the robots' Q_single values that
its pair computes as the loop stores them, here from a Q_single of random weights). A gradient iteration
of IQL updates each robot's learner: its times (the floor too) are those of the whole iteration, both
learners.

The *floor* of an update is the sum of the times of its own matrix products, each timed alone at its
shape (``torch.mm`` of random operands into a preallocated output): for every layer of the Q-network,
the online-net forward on s, the target-net forward on s' (plus the online-net forward on s' for double
DQN), the weight gradient dL/dW = g^T h and, for every layer but the first, the input gradient dL/dh = g W;
a residual over groups of robots runs its network on G rows a state (its groups: pairs or robots).
What an update does beyond the floor (bias adds, ReLU and its backward, the TD target, the loss, the
terms of the learner keys, the logged statistics, clipping, Adam) is elementwise or per-row work, and
``ratio_to_floor`` (fast / floor) is what it costs: no update of this network can take less than its
floor, and an update that spent nothing beyond its products would be at 1. The floor is the dense
update's: the last layer's input gradient counts as its product even where the fast update gathers rows
of W instead (where dL/dQ is nonzero only in the action column: no term beyond the TD error's, as for
all of today's networks but the remedy, whose L2 term reaches every action). A prior P adds no product
(its values are stored with the transitions); discrete BCQ's G and a dueling head have products the
floor does not count, so a network with either is refused.

Timing: each function (every network's fast update, reference update and products) gets its share of
``seconds`` per network; their timing blocks are interleaved over the rounds, so that all of them see
the same machine load, and each time is the median over the rounds. One torch thread by default (what
training uses); with one thread on the CPU the clock is that thread's CPU time (on a machine shared
with other work, wall time would also count the time given to others, more of it in the long blocks
of the updates than in the short ones of the products), otherwise wall time.

Output (:func:`bench_learn`; ``python -m paper_repro bench learn --json``): ``device``,
``torch_threads``, ``config``, ``clock`` (``thread_time`` or ``perf_counter``) and ``networks``: per
experiment ``role``, ``n_inputs``, ``hidden``, ``n_actions``, ``learners`` (per gradient iteration),
``batch``, ``learner_keys`` (every learner key of the experiment), ``ms_per_update``, ``floor_ms``,
``reference_ms``, ``ratio_to_floor`` (fast / floor), ``speedup_vs_reference`` (reference / fast) and the
three rates ``updates_per_s``, ``floor_updates_per_s``, ``reference_updates_per_s``.
"""

from __future__ import annotations

import dataclasses
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

from paper_repro import rules
from paper_repro.config import Experiment, load_config, resolve
from paper_repro.learn.dqn import Learners, make_learners, network_shape
from paper_repro.learn.networks import QNetwork
from paper_repro.learn.replay import ReplayMemory
from paper_repro.learn.settings import LearnerSettings, residual_terms
from paper_repro.workflow_tables import tables_of

ROOT = Path(__file__).resolve().parents[2]  # the project: what a relative config path starts from
CONFIG = "config/extensions.yaml"
REPLAY_ROWS = 4  # batches of random transitions in the memory the batch is sampled from


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def _clock(device: torch.device) -> Callable[[], float]:
    """The clock of the timings: on the CPU with one torch thread, that thread's CPU time (all of the work
    runs on it, and time the machine gives to other processes is not counted); otherwise wall time."""
    return time.thread_time if device.type == "cpu" and torch.get_num_threads() == 1 else time.perf_counter


def _median_seconds(
    fns: dict[str, tuple[Callable[[], object], float]], device: torch.device, rounds: int = 7
) -> dict[str, float]:
    """Seconds per call of each ``fn``: the median over ``rounds`` timing blocks, the blocks of all
    functions interleaved (so that they see the same machine load). ``fns``: name -> (fn, seconds to
    spend on it), after a warm-up of a tenth of that."""
    clock = _clock(device)
    calls = {}
    for name, (fn, budget) in fns.items():
        fn()
        _sync(device)
        start = clock()
        fn()
        _sync(device)
        once = max(clock() - start, 1e-7)
        for _ in range(int(0.1 * budget / once)):
            fn()
        calls[name] = max(1, int(budget / rounds / once))
    times: dict[str, list[float]] = {name: [] for name in fns}
    for _ in range(rounds):
        for name, (fn, _) in fns.items():
            _sync(device)
            start = clock()
            for _ in range(calls[name]):
                fn()
            _sync(device)
            times[name].append((clock() - start) / calls[name])
    return {name: statistics.median(t) for name, t in times.items()}


def workflow_networks(config: dict, where: str = CONFIG) -> dict[str, tuple[str, Experiment]]:
    """The networks the bench times: experiment name -> (role, experiment) of a loaded workflow config's
    Q_single (the reuse's ``q_single_source``), Q_multi of the paper's method (``tables.table5``) and of
    each remedy (``tables.remedies``), and Table 4's IQL, each where its shape or learner keys differ
    from those before it; ``where`` names the config in an error."""
    tables = tables_of(config)
    q_multi = resolve(config, tables.table5, where)
    iql = [name for name in tables.table4 if resolve(config, name, where).learner == "iql"]
    teams = config.get("many_robots", {}).get("experiments", {})
    roles = {
        q_multi.q_single_source: "Q_single",
        tables.table5: "Q_multi",
        **dict.fromkeys(tables.remedies, "Q_multi remedy"),
        **dict.fromkeys(iql, "IQL"),
        **{name: f"{resolve(config, name, where).num_robots} robots" for name in teams},
    }
    out: dict[str, tuple[str, Experiment]] = {}
    seen = set()
    for name, role in roles.items():
        e = resolve(config, name, where)
        if e.dueling or e.bcq_threshold > 0.0:
            raise ValueError(f"{name}: the floor counts no dueling head and no discrete BCQ network")
        net = (_shape(e), e.residual_prior, e.batch_size, _update_terms(e))
        if net not in seen:
            seen.add(net)
            out[name] = (role, e)
    return out


def _shape(e: Experiment) -> tuple[int, tuple[int, ...], int, int]:
    """(inputs, hidden sizes, actions, learners per gradient iteration) of the experiment's Q-networks."""
    n_inputs, n_actions, n_learners = network_shape(e)
    return n_inputs, tuple(e.hidden), n_actions, n_learners


def _mlp_shape(e: Experiment) -> tuple[int, int, int]:
    """(rows a state, inputs, actions) of the MLP that an update of the experiment runs: its Q-network's,
    or the network a residual over groups of robots shares (``learn.networks.FactoredResidual``)."""
    n_inputs, _, n_actions, _ = _shape(e)
    return residual_terms(e.num_robots, e.residual_over, n_inputs, n_actions)


def _learner_keys(e: Experiment) -> dict:
    return {f.name: getattr(e, f.name) for f in dataclasses.fields(LearnerSettings)}


def _update_terms(e: Experiment) -> tuple:
    """The experiment's learner keys as what its update computes: a float (a weight, a rate, a clipping
    norm) or ``None`` only as on or off, every other key as it is."""
    return tuple(
        (name, bool(value) if value is None or isinstance(value, float) else value)
        for name, value in _learner_keys(e).items()
    )


def _q_single(config: dict, e: Experiment) -> tuple[QNetwork, int] | None:
    """A Q_single of the architecture of the experiment's ``q_single_source`` in ``config`` (random
    weights) and its frame count, for policy reuse; ``None`` without."""
    if not e.policy_reuse:
        return None
    source = resolve(config, e.q_single_source)
    n_inputs = source.frames * rules.frame_size(source.state)
    return QNetwork(n_inputs, rules.NUM_ACTIONS, tuple(source.hidden)), source.frames


def _batch(made: Learners, n_actions: int, batch: int, device: torch.device) -> tuple[torch.Tensor, ...]:
    """One batch sampled from a memory of random transitions (the robots' Q_single values by the pair)."""
    rng = np.random.default_rng(0)
    n = REPLAY_ROWS * batch
    obs, next_obs = (rng.standard_normal((n, made.n_inputs), dtype=np.float32) for _ in range(2))
    values = made.pair.robot_values_size if made.pair is not None else 0
    replay = ReplayMemory(n, made.n_inputs, device=device, robot_values_dim=values)
    pair_values: tuple[np.ndarray, ...] = ()
    if made.pair is not None:
        with torch.no_grad():
            both = made.pair.robot_values(torch.from_numpy(np.concatenate([obs, next_obs])).to(device))
        pair_values = tuple(both.cpu().numpy().reshape(2, n, values))
    replay.add(
        obs, rng.integers(0, n_actions, n), rng.standard_normal(n, dtype=np.float32), next_obs,
        rng.random(n) < 0.05, rng.random(n) < 0.5, *pair_values,
    )  # fmt: skip
    return replay.sample(batch, rng)


def _products(e: Experiment, device: torch.device) -> dict[str, Callable[[], object]]:
    """The matrix products of one gradient iteration (module docstring), each a call into its own
    preallocated output."""
    _, hidden, _, n_learners = _shape(e)
    groups, n_inputs, n_actions = _mlp_shape(e)
    rows = groups * e.batch_size
    sizes = (n_inputs, *hidden, n_actions)
    layers = list(zip(sizes[:-1], sizes[1:], strict=True))
    forwards = 3 if e.double_dqn else 2
    shapes = [(rows, fan_in, fan_out) for fan_in, fan_out in layers] * forwards
    shapes += [(fan_out, rows, fan_in) for fan_in, fan_out in layers]  # dL/dW = g^T h
    shapes += [(rows, fan_out, fan_in) for fan_in, fan_out in layers[1:]]  # dL/dh = g W
    fns = {}
    for i, (m, k, n) in enumerate(shapes * n_learners):
        a, b = torch.randn(m, k, device=device), torch.randn(k, n, device=device)
        out = torch.empty(m, n, device=device)
        fns[f"mm{i}"] = lambda a=a, b=b, out=out: torch.mm(a, b, out=out)
    return fns


def _iteration(e: Experiment, config: dict, device: torch.device) -> Callable[[], None]:
    """One gradient iteration of the experiment's learners (``e.update``) on one fixed batch each."""
    made = make_learners(e, device, _q_single(config, e))
    batches = [_batch(made, learner.n_actions, e.batch_size, device) for learner in made.learners]

    def iteration() -> None:
        for learner, batch in zip(made.learners, batches, strict=True):
            learner.update(*batch)

    return iteration


def bench_learn(
    device: str = "cpu", seconds: float = 2.0, threads: int | None = None, config: str = CONFIG
) -> dict:
    """Time, side by side, the fast update, its matmul floor and the reference update of every network
    of :func:`workflow_networks` (module docstring: what each is, and the result's keys).

    ``seconds``: about the time spent per network (a third on each of the three). ``threads``: torch
    intra-op threads for the run (default: leave the current setting). ``config``: the workflow config,
    relative to the project root or absolute."""
    dev = torch.device(device)
    previous = torch.get_num_threads()
    if threads is not None:
        torch.set_num_threads(threads)
    try:
        torch.manual_seed(0)
        loaded = load_config(ROOT / config)
        networks = workflow_networks(loaded, config)
        fns: dict[str, tuple[Callable[[], object], float]] = {}
        products: dict[str, list[str]] = {}
        for name, (_, e) in networks.items():
            reference = dataclasses.replace(e, update="reference")
            fns[f"{name}/fast"] = (_iteration(e, loaded, dev), seconds / 3)
            fns[f"{name}/reference"] = (_iteration(reference, loaded, dev), seconds / 3)
            mms = _products(e, dev)
            products[name] = [f"{name}/{k}" for k in mms]
            fns.update({f"{name}/{k}": (fn, seconds / 3 / len(mms)) for k, fn in mms.items()})
        t = _median_seconds(fns, dev)
        result: dict = {"device": str(dev), "torch_threads": torch.get_num_threads(), "config": config}
        result["clock"] = _clock(dev).__name__
        result["networks"] = {
            name: _row(role, e, t[f"{name}/fast"], sum(t[k] for k in products[name]), t[f"{name}/reference"])
            for name, (role, e) in networks.items()
        }
    finally:
        torch.set_num_threads(previous)
    return result


def _row(role: str, e: Experiment, fast: float, floor: float, reference: float) -> dict:
    """A network's entry of the result (times in s in, ms out)."""
    n_inputs, hidden, n_actions, n_learners = _shape(e)
    groups, mlp_inputs, mlp_actions = _mlp_shape(e)
    return {
        "role": role,
        "n_inputs": n_inputs,
        "hidden": list(hidden),
        "n_actions": n_actions,
        "learners": n_learners,
        "num_robots": e.num_robots,
        "residual_over": e.residual_over if e.residual_prior != "none" else None,
        "groups": groups,
        "group_network": [mlp_inputs, *hidden, mlp_actions],
        "batch": e.batch_size,
        "learner_keys": _learner_keys(e),
        "ms_per_update": 1e3 * fast,
        "floor_ms": 1e3 * floor,
        "reference_ms": 1e3 * reference,
        "updates_per_s": 1.0 / fast,
        "floor_updates_per_s": 1.0 / floor,
        "reference_updates_per_s": 1.0 / reference,
        "ratio_to_floor": fast / floor,
        "speedup_vs_reference": reference / fast,
    }


def format_report(result: dict) -> str:
    """Human-readable lines of a :func:`bench_learn` result."""
    lines = [
        f"DQN update benchmark: the networks of {result['config']}, device {result['device']}, "
        f"torch threads {result['torch_threads']}, clock {result['clock']}",
        f"{'network':<56}{'shape':>18}{'batch':>7}{'fast ms':>9}{'floor ms':>10}{'ref ms':>9}"
        f"{'fast/floor':>12}{'ref/fast':>10}",
    ]
    for name, r in result["networks"].items():
        shape = "-".join(map(str, r["group_network"]))
        shape += f" x{r['learners']}" if r["learners"] > 1 else ""
        shape += f" on {r['groups']} {r['residual_over']}" if r["groups"] > 1 else ""
        label = f"{name} ({r['role']})"
        lines.append(
            f"{label:<56}{shape:>18}{r['batch']:>7}{r['ms_per_update']:>9.3f}"
            f"{r['floor_ms']:>10.3f}{r['reference_ms']:>9.3f}{r['ratio_to_floor']:>11.2f}x"
            f"{r['speedup_vs_reference']:>9.2f}x"
        )
    return "\n".join(lines)
