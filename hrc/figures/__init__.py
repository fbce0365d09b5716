"""matplotlib figures of the book, one submodule per topic (so notebooks stay short).

``from hrc.figures import paths as fpaths; fpaths.fig3(...)``.
"""
from . import cell, conditions, emotion, human, mpc, overview, paths, study, trust  # noqa: F401
