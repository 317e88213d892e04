"""``bench sim``: batched simulator vs the raw ``mujoco.rollout`` bound vs the composer environment."""

from __future__ import annotations

import time

import mujoco
import numpy as np
from mujoco import rollout

from paper_repro import scene
from paper_repro.scene.settings import TWO_ROBOTS
from paper_repro.sim import BatchedTransport


def _per_second(count: int, fn) -> float:
    start = time.perf_counter()
    fn()
    return count / (time.perf_counter() - start)


def bench_sim(
    num_envs: int = 64, nthread: int = 2, control_steps: int = 200, composer_steps: int = 500, seed: int = 0
) -> dict:
    """Env steps/s of the three paths for the two-robot scene, measured one after another in one run."""
    rng = np.random.default_rng(seed)
    sim = BatchedTransport(num_envs, TWO_ROBOTS, seed=seed, nthread=nthread)
    sim.reset()
    actions = rng.integers(0, 6, (control_steps, num_envs, 2))
    sim.step(actions[0])  # warm-up

    def run_batched() -> None:
        for a in actions:
            sim.step(a)

    batched = _per_second(num_envs * control_steps, run_batched)

    # The same model, threads and substeps in one rollout call: no Python between control steps.
    per_step = np.stack([sim.controls(a) for a in actions], axis=1)  # the same Table 1 commands
    controls = np.repeat(per_step, sim.n_substeps, axis=1)
    initial = sim.state_dict()["state"]
    trajectory = np.empty((num_envs, control_steps * sim.n_substeps, initial.shape[1]))
    threads = nthread if nthread > 1 else 0  # as BatchedTransport: one thread runs on the caller
    with rollout.Rollout(nthread=threads) as pool:
        datas = [mujoco.MjData(sim.model) for _ in range(max(threads, 1))]

        def run_raw() -> None:
            pool.rollout(sim.model, datas, initial, controls, state=trajectory)

        run_raw()  # warm-up
        raw = _per_second(num_envs * control_steps, run_raw)
    sim.close()

    env = scene.load(TWO_ROBOTS, seed=seed)
    env.reset()
    composer_actions = rng.integers(0, 6, (composer_steps, 2))

    def run_composer() -> None:
        for a in composer_actions:
            if env.step(a).last():
                env.reset()

    composer_rate = _per_second(composer_steps, run_composer)
    return {
        "num_envs": num_envs,
        "nthread": nthread,
        "num_robots": 2,
        "control_period_s": sim.n_substeps * sim.model.opt.timestep,
        "n_substeps": sim.n_substeps,
        "batched_steps_per_s": batched,
        "raw_bound_steps_per_s": raw,
        "composer_steps_per_s": composer_rate,
        "batched_over_raw_bound": batched / raw,
        "batched_over_composer": batched / composer_rate,
    }


def format_sim(result: dict) -> str:
    return "\n".join(
        [
            f"sim bench: 2 robots, {result['num_envs']} envs, {result['nthread']} threads, "
            f"control period {result['control_period_s']:.2f} s ({result['n_substeps']} substeps)",
            f"  batched (BatchedTransport.step)  {result['batched_steps_per_s']:>12,.0f} env steps/s",
            f"  raw bound (one mujoco.rollout)   {result['raw_bound_steps_per_s']:>12,.0f} env steps/s",
            f"  composer.Environment.step        {result['composer_steps_per_s']:>12,.0f} env steps/s",
            f"  batched / raw bound  {result['batched_over_raw_bound']:6.2f}   (target >= 0.5)",
            f"  batched / composer   {result['batched_over_composer']:6.1f}   (target >= 5)",
        ]
    )
