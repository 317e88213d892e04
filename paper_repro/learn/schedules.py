"""Per-episode schedules in one place: stage (Algorithm 1, line 5), epsilon (line 8), psi (Algorithm 2).

``episode`` is 0-based and counts episodes in the order they start.
"""

from __future__ import annotations

import math


def stage(episode: int, episodes: int, num_stages: int, curriculum: str) -> int:
    """Region-growing stage j = floor(episode * H / M) + 1; the whole arena (j = H) without curriculum."""
    if curriculum == "none":
        return num_stages
    return min(episode * num_stages // episodes, num_stages - 1) + 1


def _stage_bounds(episode: int, episodes: int, num_stages: int, curriculum: str) -> tuple[int, int]:
    """First episode of the episode's stage and the number of episodes in it."""
    if curriculum == "none":
        return 0, episodes
    j = stage(episode, episodes, num_stages, curriculum)
    first = math.ceil((j - 1) * episodes / num_stages)
    end = math.ceil(j * episodes / num_stages)
    return first, end - first


def epsilon(
    episode: int, episodes: int, num_stages: int, curriculum: str, initial: float, final: float
) -> float:
    """Linear from ``initial`` at the first episode of each stage to ``final`` at its last one, reset when
    a stage begins (Sec. 7.2, Fig. 5); over all M episodes without curriculum."""
    first, length = _stage_bounds(episode, episodes, num_stages, curriculum)
    fraction = (episode - first) / max(length - 1, 1)
    return initial * (1.0 - fraction) + final * fraction


def psi(episode: int, episodes: int) -> float:
    """Probability of acting with Q_single (Algorithm 2): linear from 1.0 to 0.0 over the M episodes."""
    return 1.0 - episode / max(episodes - 1, 1)
