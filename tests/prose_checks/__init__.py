"""The checks behind tests/test_prose.py: each reads committed results and says whether one
sentence of the docs still holds. Standard library only (no JAX). One module per group of pages."""

from ._files import ROOT  # noqa: F401
from .engines_and_speed import *  # noqa: F401,F403
from .results import *  # noqa: F401,F403
from .verdict import *  # noqa: F401,F403
