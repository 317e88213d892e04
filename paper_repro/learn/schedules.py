"""Per-episode schedules in one place: stage (Algorithm 1, line 5), epsilon (line 8), psi (Algorithm 2).

``episode`` is 0-based and counts episodes in the order they start.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any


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


@dataclass(frozen=True)
class Schedule:
    """The per-episode schedules of one experiment (the training loop's and the SB3 cross-check's): an
    episode index outside 0..M-1 (an idle env's -1, an SB3 episode started after the M-th) counts as the
    nearest episode of the run."""

    episodes: int
    """M."""
    num_stages: int
    """H."""
    curriculum: str
    """``region`` or ``none``."""
    epsilon_initial: float
    epsilon_final: float

    @classmethod
    def of(cls, experiment: Any) -> Schedule:
        """The schedule of an experiment (``config.Experiment``, or anything with these fields)."""
        return cls(**{f.name: getattr(experiment, f.name) for f in dataclasses.fields(cls)})

    def _clamped(self, episode: int) -> int:
        return min(max(int(episode), 0), self.episodes - 1)

    def stage(self, episode: int) -> int:
        """Algorithm 1, line 5: the region-growing stage j of ``episode``."""
        return stage(self._clamped(episode), self.episodes, self.num_stages, self.curriculum)

    def epsilon(self, episode: int) -> float:
        """Algorithm 1, line 8: the exploration probability of ``episode``."""
        return epsilon(
            self._clamped(episode), self.episodes, self.num_stages, self.curriculum, self.epsilon_initial,
            self.epsilon_final,
        )  # fmt: skip

    def psi(self, episode: int) -> float:
        """Algorithm 2: the probability that Q_single acts in ``episode``."""
        return psi(self._clamped(episode), self.episodes)
