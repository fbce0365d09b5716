"""One closed-loop trial (Alg. 2, §V): the loop, its log and `run_trial` (`loop`), the sensing block
(`tracking`), the injected faults (`faults`), who sets the speed (`speed`), the robot's side of the task (`sequencer`) and the
event log (`events`).

The package imports its submodules lazily (PEP 562): ``hrc.trial.NAME`` and ``from hrc.trial import NAME``
load the submodule that defines NAME on first use, so importing one submodule does not import the
others (and no submodule waits for this file).
Today's public names of the former flat ``hrc/trial.py`` (now ``trial/loop.py``) stay importable
from the package.
"""
import importlib

_SUBMODULES = ('events', 'faults', 'loop', 'sequencer', 'speed', 'tracking')
_EXPORTS = {
    "COLUMN_NAMES": "loop", "CONDITIONS": "loop", "Column": "loop", "Condition": "loop", "DEFAULT": "loop",
    "Events": "loop", "Faults": "loop", "HandTracker": "loop", "LOG_COLUMNS": "loop", "Params": "loop",
    "SPEED_SOURCES": "loop", "Sequencer": "loop", "TRACKING_LOST_FRAMES": "loop", "TrialLoop": "loop",
    "TrialResult": "loop", "initial_q": "loop", "make_mpc": "loop", "run_trial": "loop",
}
"""Public name -> the submodule that provides it."""
__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _SUBMODULES:
        return importlib.import_module(f"{__name__}.{name}")
    try:
        sub = _EXPORTS[name]
    except KeyError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
    value = getattr(importlib.import_module(f"{__name__}.{sub}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS) | set(_SUBMODULES))
