"""The book's machinery: build and student edition (`booktools`), `make lab` (`lab`), headless
Chromium (`browser`), the exercises' checkers (`exercises`), the timings of chapter 11
(`bench`, `bench_direct`, `bench_tick`).

The package imports its submodules lazily (PEP 562): ``hrc.book.NAME`` and ``from hrc.book import NAME``
load the submodule that defines NAME on first use, so importing one submodule does not import the
others (and no submodule waits for this file).
"""
from .._lazy import attach

_SUBMODULES = ('bench', 'bench_direct', 'bench_tick', 'booktools', 'browser', 'exercises', 'lab')
_EXPORTS: dict[str, str] = {}
"""Public name -> the submodule that provides it."""
__all__ = sorted(_EXPORTS)

__getattr__, __dir__ = attach(__name__, _SUBMODULES, _EXPORTS)
