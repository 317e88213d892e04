"""The experiment key ``update``: which learner runs the gradient step (``learn.learner``; tested equal)."""

from __future__ import annotations

from paper_repro.learn.fast_update import FastLearner
from paper_repro.learn.learner import Learner
from paper_repro.learn.reference_update import ReferenceLearner

LEARNERS: dict[str, type[Learner]] = {"fast": FastLearner, "reference": ReferenceLearner}
