"""One closed-loop trial (Alg. 2, §V): the loop, its log and `run_trial` (`loop`), the sensing block
(`tracking`), the injected faults (`faults`), who sets the speed (`speed`), the robot's side of the task (`sequencer`) and the
event log (`events`).

The package imports its submodules lazily (PEP 562): ``hrc.trial.NAME`` and ``from hrc.trial import NAME``
load the submodule that defines NAME on first use, so importing one submodule does not import the
others (and no submodule waits for this file).
Today's public names of the former flat ``hrc/trial.py`` (now ``trial/loop.py``) stay importable
from the package.
"""
from .._lazy import attach

_SUBMODULES = ('events', 'faults', 'loop', 'sequencer', 'speed', 'tracking')
_EXPORTS = {
    "COLUMN_NAMES": "loop", "CONDITIONS": "loop", "Column": "loop", "Condition": "loop", "DEFAULT": "loop",
    "Events": "loop", "Faults": "loop", "HandTracker": "loop", "LOG_COLUMNS": "loop", "Params": "loop",
    "SPEED_SOURCES": "loop", "Sequencer": "loop", "TRACKING_LOST_FRAMES": "loop", "TrialLoop": "loop",
    "TrialResult": "loop", "initial_q": "loop", "make_mpc": "loop", "run_trial": "loop",
}
"""Public name -> the submodule that provides it."""
__all__ = sorted(_EXPORTS)

__getattr__, __dir__ = attach(__name__, _SUBMODULES, _EXPORTS)
