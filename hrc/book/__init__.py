"""The book's machinery: build and student edition (`booktools`), `make lab` (`lab`), headless
Chromium (`browser`), the exercises' checkers (`exercises`), the timings of chapter 11
(`bench`, `bench_direct`, `bench_tick`).

The package imports its submodules lazily (PEP 562): ``hrc.book.NAME`` and ``from hrc.book import NAME``
load the submodule that defines NAME on first use, so importing one submodule does not import the
others (and no submodule waits for this file).
"""
import importlib

_SUBMODULES = ('bench', 'bench_direct', 'bench_tick', 'booktools', 'browser', 'exercises', 'lab')
_EXPORTS: dict[str, str] = {}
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
