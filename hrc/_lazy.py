"""Lazy packages (PEP 562), the one mechanism behind every ``hrc`` subpackage's ``__init__``.

``package.NAME`` imports the submodule NAME, or the submodule that ``exports[NAME]`` names and takes
NAME from it, on first use (then kept in the package's namespace): importing one submodule does not
import its siblings, and no submodule waits for its package's ``__init__``.
"""
import importlib
import sys


def attach(package: str, submodules, exports: dict):
    """``__getattr__`` and ``__dir__`` for the package named ``package`` (call from its ``__init__``
    with ``__name__``): ``submodules`` are importable as attributes, ``exports`` maps each public name
    to the submodule that defines it."""
    subs = frozenset(submodules)

    def __getattr__(name: str):
        if name in subs:
            return importlib.import_module(f"{package}.{name}")
        try:
            sub = exports[name]
        except KeyError:
            raise AttributeError(f"module {package!r} has no attribute {name!r}") from None
        value = getattr(importlib.import_module(f"{package}.{sub}"), name)
        setattr(sys.modules[package], name, value)
        return value

    def __dir__() -> list[str]:
        return sorted(set(vars(sys.modules[package])) | set(exports) | subs)

    return __getattr__, __dir__
