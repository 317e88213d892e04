"""Shared test setup."""

import paper_repro  # noqa: F401  (imported first: it tells dm_control not to probe for an OpenGL display)
