"""`hrc play` and a class's own study: the server and CLI (`server`), one game (`session`), the
person at the table (`player`), the class's rows (`classroom`) and `hrc analyze` (`analysis`).

The package imports its submodules lazily (PEP 562): ``hrc.play.NAME`` and ``from hrc.play import NAME``
load the submodule that defines NAME on first use, so importing one submodule does not import the
others (and no submodule waits for this file).
Today's public names of the former flat ``hrc/play.py`` (now ``play/server.py``) stay importable
from the package.
"""
from .._lazy import attach

_SUBMODULES = ('analysis', 'classroom', 'player', 'server', 'session')
_EXPORTS = {
    "CAMERA": "server", "CONDITIONS": "server", "CSP": "server", "Game": "server", "LOOPBACK_HOSTS": "server",
    "MAX_MESSAGE_BYTES": "server", "NAME_RULE": "server", "add_parser": "server", "check_args": "server",
    "check_sequence": "server", "cmd_play": "server", "loopback_host": "server", "serve": "server",
    "session_dir": "server",
}
"""Public name -> the submodule that provides it."""
__all__ = sorted(_EXPORTS)

__getattr__, __dir__ = attach(__name__, _SUBMODULES, _EXPORTS)
