"""Shared test configuration: a headless matplotlib and a hypothesis profile without deadlines."""

import os

os.environ.setdefault("MPLBACKEND", "Agg")

from hypothesis import settings

settings.register_profile("optiloc", deadline=None, max_examples=60)
settings.load_profile("optiloc")
