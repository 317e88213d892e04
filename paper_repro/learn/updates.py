"""The experiment key ``update``: which learner runs the gradient step (``learn.learner``; tested equal)."""

from __future__ import annotations

from paper_repro.learn.fast_factored import FactoredFastLearner
from paper_repro.learn.fast_update import FastLearner
from paper_repro.learn.learner import Learner
from paper_repro.learn.reference_update import ReferenceLearner
from paper_repro.learn.settings import UpdateSettings

LEARNERS: dict[str, type[Learner]] = {"fast": FastLearner, "reference": ReferenceLearner}


def learner_class(update: str, settings: UpdateSettings, dueling: bool = False) -> type[Learner]:
    """The learner of ``update``: ``reference``, or ``fast``, the hand-written update where it implements
    every term of ``settings`` (the workflow's tables'), else the reference, where each term beyond those
    is written once (``FastLearner.unimplemented``)."""
    if update not in LEARNERS:
        raise ValueError(f"update must be one of {sorted(LEARNERS)}, got {update!r}")
    if update == "fast" and FastLearner.unimplemented(settings, dueling):
        return ReferenceLearner
    if update == "fast" and settings.residual_over != "team":
        return FactoredFastLearner  # R summed over groups of robots: its own joint tables
    return LEARNERS[update]
