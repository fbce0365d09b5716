"""The simulated cell (Fig. 1b, §V-D): the MJCF (`model`), the physics `CellSim` (`sim`), the
dm-control composer task (`env`).

The package imports its submodules lazily (PEP 562): ``hrc.cell.NAME`` and ``from hrc.cell import NAME``
load the submodule that defines NAME on first use, so importing one submodule does not import the
others (and no submodule waits for this file).
Today's public names of the former flat ``hrc/cell.py`` (now ``cell/sim.py``) stay importable
from the package.
"""
from .._lazy import attach

_SUBMODULES = ('env', 'model', 'sim')
_EXPORTS = {
    "CellSim": "sim", "DEFAULT": "sim", "HAND": "sim", "LIMIT_MARGIN": "sim", "PARTS": "sim", "Params": "sim",
    "cell_mjcf": "sim", "cell_xml": "sim", "make_env": "sim", "part_names": "sim", "safe_qdot": "sim",
}
"""Public name -> the submodule that provides it."""
__all__ = sorted(_EXPORTS)

__getattr__, __dir__ = attach(__name__, _SUBMODULES, _EXPORTS)
