"""Sample paths of evaluation episodes: re-simulated trajectories (Figure 7) and rerun recordings.

``trace_episodes(run, [k, ...])`` replays episode k of ``evaluate_run``'s per-episode CSV bit for bit: the
same fixed test starts, simulator seed, policy (epsilon and seed) and batch size, so that the per-env
noise and exploration streams match. ``record(trajectory, path)`` writes one ``.rrd`` recording of it
(top-down view and time series; open it with ``rerun FILE.rrd``); ``record_run`` does both and names the
files ``{experiment}_seed{seed}_ep{k}.rrd`` (``data/recordings/`` in the data contract).

python -m paper_repro record --run DIR --episodes K [K ...] --out-dir DIR [--total N] [--noise S]
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from paper_repro import rules
from paper_repro.run.evaluate import TEST_SEED, evaluate_policy, evaluation_setup

APPLICATION_ID = "paper_repro"
HEADING_LENGTH = 0.3  # m, length of a robot's heading arrow
GOAL_SEGMENTS = 64  # vertices of the goal circle

# RGBA colours of the recording.
WALL_COLOR = (120, 120, 120, 255)
GOAL_COLOR = (40, 170, 70, 255)
PALLET_COLOR = (180, 120, 50, 255)
ROBOT_COLORS = ((40, 110, 220, 255), (220, 60, 60, 255), (150, 70, 200, 255), (20, 160, 160, 255))
REWARD_COLOR = (200, 80, 200, 255)
DISTANCE_COLOR = (180, 120, 50, 255)


@dataclass(frozen=True, eq=False)
class Trajectory:
    """One evaluation episode of a trained run, with the start: ``T`` control steps, ``T + 1`` poses.

    ``reward[t]`` is the eq. 7 reward of the step from pose ``t`` to pose ``t + 1``; ``noise`` (eq. 8
    sigma) and ``epsilon`` (of the policy) say how the episode was played. The arrays are read-only.
    """

    experiment: str
    seed: int
    episode: int
    control_period: float
    robot_poses: np.ndarray  # (T + 1, R, 3)
    pallet_pose: np.ndarray  # (T + 1, 3)
    reward: np.ndarray  # (T,)
    success: bool
    noise: float = 0.0
    epsilon: float = 0.0

    def __post_init__(self) -> None:
        steps = len(self.reward)
        if self.reward.shape != (steps,) or steps < 1:
            raise ValueError(f"reward must have shape (T,) with T >= 1, got {self.reward.shape}")
        if (
            self.robot_poses.ndim != 3
            or self.robot_poses.shape[0] != steps + 1
            or self.robot_poses.shape[2] != 3
        ):
            raise ValueError(f"robot_poses must have shape ({steps + 1}, R, 3), got {self.robot_poses.shape}")
        if self.pallet_pose.shape != (steps + 1, 3):
            raise ValueError(f"pallet_pose must have shape ({steps + 1}, 3), got {self.pallet_pose.shape}")
        for array in (self.robot_poses, self.pallet_pose, self.reward):
            array.setflags(write=False)

    @property
    def steps(self) -> int:
        """T: control steps of the episode."""
        return len(self.reward)

    @property
    def total_reward(self) -> float:
        """The return, summed step by step as the evaluation does (equal to its ``reward`` column)."""
        return float(np.cumsum(self.reward)[-1])

    @property
    def num_robots(self) -> int:
        return self.robot_poses.shape[1]

    @property
    def sim_time(self) -> np.ndarray:
        """Seconds since the start at each pose, ``(T + 1,)``."""
        return np.arange(self.steps + 1) * self.control_period

    @property
    def name(self) -> str:
        """``{experiment}_seed{seed}_ep{episode}``: the recording's file stem."""
        return f"{self.experiment}_seed{self.seed}_ep{self.episode}"


# --- Input checks --------------------------------------------------------------------------------------
def _check_total(total: int) -> int:
    if isinstance(total, bool) or not isinstance(total, int | np.integer) or total < 1:
        raise ValueError(f"total must be a positive integer (the evaluation's episode count), got {total!r}")
    return int(total)


def _check_episodes(episodes: list[int], total: int) -> list[int]:
    if isinstance(episodes, int | np.integer | str) or len(episodes) == 0:
        raise ValueError(f"episodes must be a non-empty list of episode indices, got {episodes!r}")
    for k in episodes:
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or not 0 <= k < total:
            raise ValueError(f"episodes: index {k!r} is not an integer in 0..{total - 1} (total={total})")
    return [int(k) for k in episodes]


# --- Trajectories --------------------------------------------------------------------------------------
def trace_episodes(
    run: str | Path,
    episodes: list[int],
    noise: float = 0.0,
    epsilon: float | None = None,
    total: int = 200,
    nthread: int | None = None,
    pallet_mass: float | None = None,
    num_robots: int | None = None,
) -> list[Trajectory]:
    """Episodes ``k`` (in the given order) of ``evaluate_run(run, episodes=total, noise=noise,
    epsilon=epsilon, pallet_mass=pallet_mass, num_robots=num_robots)``, with the requested envs' poses kept
    after every step. With noise or exploration the whole batch of ``total`` fixed test starts is
    simulated, as the evaluation does (their random streams are drawn for the whole batch); a greedy policy
    without noise draws nothing, each episode depends on its own start only, and only the requested ones
    are simulated (tested equal to the whole batch's)."""
    rules.check_non_negative("noise", noise)
    total = _check_total(total)
    episodes = _check_episodes(episodes, total)
    # Exactly evaluate_run: all `total` starts are drawn at once (the first k starts of a smaller set
    # differ), and the noise and exploration streams are drawn for the whole batch.
    setup = evaluation_setup(run, total, epsilon, pallet_mass, num_robots)
    policy, starts = setup.policy, setup.starts
    wanted = sorted(set(episodes))
    simulated = wanted if noise == 0.0 and policy.epsilon == 0.0 else list(range(total))
    starts = (starts[0][simulated], starts[1][simulated])
    rows_of = {k: simulated.index(k) for k in wanted}  # each requested episode's env in the batch
    robots = {k: [starts[0][i].copy()] for k, i in rows_of.items()}
    pallet = {k: [starts[1][i].copy()] for k, i in rows_of.items()}
    rewards: dict[int, list[float]] = {k: [] for k in wanted}

    def on_step(reward: np.ndarray, info: dict, running: np.ndarray) -> None:
        for k, i in rows_of.items():
            if running[i]:
                robots[k].append(info["robot_poses"][i].copy())
                pallet[k].append(info["pallet_pose"][i].copy())
                rewards[k].append(float(reward[i]))

    scene = setup.scene.replace(action_noise=noise)
    rows = evaluate_policy(policy, scene, starts, seed=TEST_SEED, nthread=nthread, on_step=on_step)
    traces = {
        k: Trajectory(
            experiment=setup.experiment.name,
            seed=int(setup.seed),
            episode=k,
            control_period=scene.control_period,
            robot_poses=np.stack(robots[k]),
            pallet_pose=np.stack(pallet[k]),
            reward=np.array(rewards[k]),
            success=bool(rows[i]["success"]),
            noise=float(noise),
            epsilon=float(policy.epsilon),
        )
        for k, i in rows_of.items()
    }
    return [traces[k] for k in episodes]


# --- Recordings ----------------------------------------------------------------------------------------
def _closed(corners: np.ndarray) -> np.ndarray:
    """A closed line strip ``(5, 2)`` through 4 corners ``(4, 2)``."""
    return np.concatenate([corners, corners[:1]])


def _walls() -> list[np.ndarray]:
    (x0, x1), (y0, y1) = rules.ARENA_X, rules.ARENA_Y
    return [
        np.array([[x0, y1], [x1, y1]]),  # north
        np.array([[x1, y1], [x1, y0]]),  # east
        np.array([[x1, y0], [x0, y0]]),  # south
        np.array([[x0, y0], [x0, y1]]),  # west
    ]


def _goal_circle() -> np.ndarray:
    angle = np.linspace(0.0, 2 * np.pi, GOAL_SEGMENTS + 1)
    return rules.GOAL + rules.D_SUCCESS * np.stack([np.cos(angle), np.sin(angle)], axis=-1)


def blueprint():  # -> rrb.Blueprint
    """Top-down view of ``world`` beside the reward and pallet-goal distance plots, played in sim time."""
    import rerun.blueprint as rrb

    margin = 0.5
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial2DView(
                origin="world",
                name="Warehouse (top-down)",
                visual_bounds=rrb.VisualBounds2D(
                    x_range=[rules.ARENA_X[0] - margin, rules.ARENA_X[1] + margin],
                    y_range=[rules.ARENA_Y[0] - margin, rules.ARENA_Y[1] + margin],
                ),
            ),
            rrb.Vertical(
                rrb.TimeSeriesView(origin="plots/reward", name="Step reward (eq. 7)"),
                rrb.TimeSeriesView(origin="plots/pallet_goal_distance", name="Pallet-goal distance (m)"),
            ),
            column_shares=[2, 1],
        ),
        rrb.TimePanel(timeline="sim_time"),
        collapse_panels=True,
    )


def _log_static(rec) -> None:  # rec: rr.RecordingStream
    """The static scene (walls, goal) and the plot styles of a recording."""
    import rerun as rr

    rec.log("world/walls", rr.LineStrips2D(_walls(), radii=0.04, colors=WALL_COLOR), static=True)
    rec.log(
        "world/goal",
        rr.LineStrips2D([_goal_circle()], radii=0.015, colors=GOAL_COLOR, labels="goal"),
        static=True,
    )
    rec.log("world/goal_centre", rr.Points2D([rules.GOAL], radii=0.03, colors=GOAL_COLOR), static=True)
    rec.log("plots/reward", rr.SeriesLines(names="reward", colors=REWARD_COLOR, widths=1.5), static=True)
    rec.log(
        "plots/pallet_goal_distance",
        rr.SeriesLines(names="d(o, g)", colors=DISTANCE_COLOR, widths=1.5),
        static=True,
    )
    rec.log("plots/pallet_goal_distance/d_success", rr.SeriesLines(names="d_success"), static=True)


def record(trajectory: Trajectory, path: str | Path) -> Path:
    """Write ``trajectory`` as one rerun recording at ``path`` (``.rrd``) and return the path.

    Entities: ``world/walls`` and ``world/goal`` (static), ``world/pallet``, ``world/robot_{i}/footprint``
    and ``.../heading``, ``world/trails/{pallet,robot_{i}}`` (the path so far), ``plots/reward`` and
    ``plots/pallet_goal_distance``; timelines ``step`` (sequence) and ``sim_time`` (duration, s).
    """
    import rerun as rr

    t = trajectory
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream(APPLICATION_ID)
    rec.save(path, default_blueprint=blueprint())
    rec.send_recording_name(f"{t.experiment} seed {t.seed} episode {t.episode}")
    rec.send_property(
        "episode",
        rr.AnyValues(
            experiment=t.experiment, seed=t.seed, episode=t.episode, steps=t.steps, success=t.success,
            total_reward=t.total_reward, noise=t.noise, epsilon=t.epsilon,
            control_period=t.control_period,
        ),
    )  # fmt: skip

    _log_static(rec)
    pallet_corners = rules.pallet_corners(t.pallet_pose)  # (T + 1, 4, 2)
    robot_corners = rules.robot_corners(t.robot_poses)  # (T + 1, R, 4, 2)
    distance = rules.pallet_goal_distance(t.pallet_pose)  # (T + 1,)
    heading = HEADING_LENGTH * np.stack(
        [np.cos(t.robot_poses[..., 2]), np.sin(t.robot_poses[..., 2])], axis=-1
    )  # (T + 1, R, 2)
    robot_colors = [ROBOT_COLORS[i % len(ROBOT_COLORS)] for i in range(t.num_robots)]

    for step in range(t.steps + 1):
        rec.set_time("step", sequence=step)
        rec.set_time("sim_time", duration=step * t.control_period)
        rec.log(
            "world/pallet",
            rr.LineStrips2D(
                [_closed(pallet_corners[step])], radii=0.02, colors=PALLET_COLOR, labels="pallet"
            ),
        )
        rec.log(
            "world/trails/pallet",
            rr.LineStrips2D([t.pallet_pose[: step + 1, :2]], radii=0.01, colors=PALLET_COLOR),
        )
        for i, color in enumerate(robot_colors):
            rec.log(
                f"world/robot_{i}/footprint",
                rr.LineStrips2D([_closed(robot_corners[step, i])], radii=0.015, colors=color),
            )
            rec.log(
                f"world/robot_{i}/heading",
                rr.Arrows2D(
                    origins=[t.robot_poses[step, i, :2]], vectors=[heading[step, i]], radii=0.015,
                    colors=color, labels=f"robot {i}",
                ),
            )  # fmt: skip
            rec.log(
                f"world/trails/robot_{i}",
                rr.LineStrips2D([t.robot_poses[: step + 1, i, :2]], radii=0.008, colors=color),
            )
        rec.log("plots/pallet_goal_distance", rr.Scalars(float(distance[step])))
        rec.log("plots/pallet_goal_distance/d_success", rr.Scalars(rules.D_SUCCESS))
        if step > 0:
            rec.log("plots/reward", rr.Scalars(float(t.reward[step - 1])))
    rec.flush()
    rec.disconnect()  # closes the file sink: the footer is written
    return path


def record_run(
    run: str | Path,
    episodes: list[int],
    out_dir: str | Path,
    total: int = 200,
    noise: float = 0.0,
    epsilon: float | None = None,
    nthread: int | None = None,
    pallet_mass: float | None = None,
    num_robots: int | None = None,
) -> list[Path]:
    """``python -m paper_repro record``: ``out_dir/{experiment}_seed{seed}_ep{k}.rrd`` for each episode
    ``k`` of the run's evaluation on ``total`` fixed test starts (see :func:`trace_episodes`; with
    ``num_robots``, a one-robot run's Q_single on each of that many robots:
    ``{experiment}_{num_robots}robots_seed{seed}_ep{k}.rrd``)."""
    trajectories = trace_episodes(
        run, episodes, noise=noise, epsilon=epsilon, total=total, nthread=nthread, pallet_mass=pallet_mass,
        num_robots=num_robots,
    )  # fmt: skip
    out_dir = Path(out_dir)
    team = "" if num_robots is None else f"_{num_robots}robots"
    return [record(t, out_dir / f"{t.experiment}{team}_seed{t.seed}_ep{t.episode}.rrd") for t in trajectories]
