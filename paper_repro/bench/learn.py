"""Benchmark of the DQN update (eq. 4, Table 2: batch 512) against its matmul floor and the reference.

The *floor* of an update is the sum of the times of its own matrix products, each timed alone at its
shape: the online-net forward on s, the target-net forward on s' (plus the online-net forward on s'
for double DQN), and the backward products (weight gradients of every layer, input gradients of every
layer but the first).
"""

from __future__ import annotations

import copy
import dataclasses
import statistics
import time
from collections.abc import Callable

import torch

from paper_repro.learn.fast_update import FastLearner
from paper_repro.learn.networks import QNetwork, reference_optimizer
from paper_repro.learn.reference_update import reference_update
from paper_repro.learn.settings import UpdateSettings

BATCH = 512
HIDDEN = (64, 64)
NETS = {"single": (6, 6), "multi": (36, 36)}  # (n_inputs, n_actions)
# eq. 4 with Table 2 (gamma 0.999, lr 0.001, squared TD error, no double DQN, no clipping, one-step target)
EQ4 = UpdateSettings(gamma=0.999, lr=1e-3, loss="mse", double_dqn=False, grad_clip=None, n_step=1)
VARIANT = dataclasses.replace(EQ4, loss="huber", double_dqn=True, grad_clip=1.0)


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def _median_seconds(
    fns: dict[str, tuple[Callable[[], object], float]], device: torch.device, rounds: int = 7
) -> dict[str, float]:
    """Seconds per call of each ``fn``: the median over ``rounds`` timing blocks, the blocks of all
    functions interleaved (so that they see the same machine load). ``fns``: name -> (fn, seconds to
    spend on it), after a warm-up of a tenth of that."""
    calls = {}
    for name, (fn, budget) in fns.items():
        fn()
        _sync(device)
        start = time.perf_counter()
        fn()
        _sync(device)
        once = max(time.perf_counter() - start, 1e-7)
        for _ in range(int(0.1 * budget / once)):
            fn()
        calls[name] = max(1, int(budget / rounds / once))
    times: dict[str, list[float]] = {name: [] for name in fns}
    for _ in range(rounds):
        for name, (fn, _) in fns.items():
            _sync(device)
            start = time.perf_counter()
            for _ in range(calls[name]):
                fn()
            _sync(device)
            times[name].append((time.perf_counter() - start) / calls[name])
    return {name: statistics.median(t) for name, t in times.items()}


def _matmul_shapes(
    n_inputs: int, n_actions: int, settings: UpdateSettings, batch: int
) -> list[tuple[int, int, int]]:
    """(m, k, n) of every matrix product of one update (see the module docstring)."""
    sizes = (n_inputs, *HIDDEN, n_actions)
    layers = list(zip(sizes[:-1], sizes[1:], strict=True))
    forwards = 3 if settings.double_dqn else 2
    shapes = [(batch, fan_in, fan_out) for fan_in, fan_out in layers] * forwards
    shapes += [(fan_out, batch, fan_in) for fan_in, fan_out in layers]  # dL/dW = g^T h
    shapes += [(batch, fan_out, fan_in) for fan_in, fan_out in layers[1:]]  # dL/dh = g W
    return shapes


def _bench_net(
    n_inputs: int, n_actions: int, settings: UpdateSettings, device: torch.device, seconds: float
) -> dict[str, float]:
    """Fast update, reference update and floor of one net; a third of ``seconds`` for each."""
    gen = torch.Generator().manual_seed(0)
    batch = (
        torch.randn(BATCH, n_inputs, generator=gen).to(device),
        torch.randint(0, n_actions, (BATCH,), generator=gen).to(device),
        torch.randn(BATCH, generator=gen).to(device),
        torch.randn(BATCH, n_inputs, generator=gen).to(device),
        (torch.rand(BATCH, generator=gen) < 0.05).to(device),
    )
    learner = FastLearner(n_inputs, n_actions, HIDDEN, settings, device)
    online = QNetwork(n_inputs, n_actions, HIDDEN).to(device)
    target = copy.deepcopy(online)
    optimizer = reference_optimizer(online, settings)
    fns: dict[str, tuple[Callable[[], object], float]] = {
        "fast": (lambda: learner.update(*batch), seconds / 3),
        # reference_update returns floats (a host sync per call), as a plain training loop logs them.
        "reference": (lambda: reference_update(online, target, optimizer, batch, settings), seconds / 3),
    }
    shapes = _matmul_shapes(n_inputs, n_actions, settings, BATCH)
    for i, (m, k, n) in enumerate(shapes):
        a, b = torch.randn(m, k, device=device), torch.randn(k, n, device=device)
        out = torch.empty(m, n, device=device)
        fns[f"mm{i}"] = (lambda a=a, b=b, out=out: torch.mm(a, b, out=out), seconds / 3 / len(shapes))
    t = _median_seconds(fns, device)
    learner.pop_stats()
    fast, ref = t["fast"], t["reference"]
    floor = sum(t[f"mm{i}"] for i in range(len(shapes)))
    return {
        "ms_per_update": 1e3 * fast,
        "floor_ms": 1e3 * floor,
        "reference_ms": 1e3 * ref,
        "updates_per_s": 1.0 / fast,
        "floor_updates_per_s": 1.0 / floor,
        "reference_updates_per_s": 1.0 / ref,
        "ratio_to_floor": fast / floor,
        "speedup_vs_reference": ref / fast,
    }


def bench_learn(device: str = "cpu", seconds: float = 2.0, threads: int | None = None) -> dict:
    """Time the fast update, its matmul floor and the reference update (batch 512, hidden 64-64).

    ``seconds``: about the time spent per net (three nets). ``threads``: torch intra-op threads for the
    run (default: leave the current setting). Returns ``{"device", "torch_threads", "batch", "single":
    {...}, "multi": {...}, "multi_huber_double_clip": {...}}``, each net with ``updates_per_s``,
    ``floor_updates_per_s``, ``reference_updates_per_s``, ``ratio_to_floor``, ``speedup_vs_reference``
    and the same times in ms.
    """
    dev = torch.device(device)
    previous = torch.get_num_threads()
    if threads is not None:
        torch.set_num_threads(threads)
    try:
        result: dict = {"device": str(dev), "torch_threads": torch.get_num_threads(), "batch": BATCH}
        for name, (n_inputs, n_actions) in NETS.items():
            result[name] = _bench_net(n_inputs, n_actions, EQ4, dev, seconds)
        result["multi_huber_double_clip"] = _bench_net(*NETS["multi"], VARIANT, dev, seconds)
    finally:
        torch.set_num_threads(previous)
    return result


def format_report(result: dict) -> str:
    """Human-readable lines of a :func:`bench_learn` result."""
    lines = [
        f"DQN update benchmark: device {result['device']}, torch threads {result['torch_threads']}, "
        f"batch {result.get('batch', BATCH)}, hidden {'-'.join(map(str, HIDDEN))}",
        f"{'net':<26}{'fast ms':>9}{'floor ms':>10}{'ref ms':>9}{'fast/floor':>12}{'ref/fast':>10}"
        f"{'updates/s':>11}",
    ]
    for name, r in result.items():
        if isinstance(r, dict):
            lines.append(
                f"{name:<26}{r['ms_per_update']:>9.3f}{r['floor_ms']:>10.3f}{r['reference_ms']:>9.3f}"
                f"{r['ratio_to_floor']:>11.2f}x{r['speedup_vs_reference']:>9.2f}x{r['updates_per_s']:>11.0f}"
            )
    return "\n".join(lines)
