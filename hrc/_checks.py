"""Input checks shared by the library: one set of rules, one style of message.

Every check returns the value converted (``float``, ``int``, a float array) or raises
``ValueError("<name> = <value> is invalid: <rule>")``. Numbers are real numbers: a ``bool`` is
refused (``True`` is not 1.0 m), and so is a string (``"0.8"`` is text read from somewhere, not a
number; convert it where it is read). NaN and infinities are refused everywhere.

Private: modules call these and keep their own public messages' wording in ``rule``.
"""
from __future__ import annotations

import math
import numbers
import sys
from collections.abc import Callable, Iterable

import numpy as np

_F64 = np.dtype(np.float64)

FINITE = "must be finite"
"""The default rule of :func:`number`."""


def kind(value) -> str:
    """'a str', 'a bool', 'None', ... for the message about a value of the wrong type."""
    if value is None:
        return "None"
    name = type(value).__name__
    return f"an {name}" if name[:1] in "aeiou" else f"a {name}"


def real_or_none(value) -> float | None:
    """``value`` as a float when it is a real number (a 0-d numeric array included); None when it
    is not one (bools and strings are not)."""
    if isinstance(value, (bool, np.bool_)):
        return None
    if isinstance(value, numbers.Real):
        return float(value)
    if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf":
        return float(value)
    return None


def number(value, name: str, rule: str = FINITE, ok: Callable[[float], bool] | None = None) -> float:
    """``value`` as a float if it is a finite real number (not a bool, not a string) for which
    ``ok`` holds; otherwise ValueError "``name`` = value is invalid: ``rule``" (for a value that
    is no number at all the message says so first)."""
    if value.__class__ is float and math.isfinite(value) and (ok is None or ok(value)):
        return value                       # fast path: a finite Python float that passes (float(value) is value)
    x = real_or_none(value)
    if x is None:
        extra = "" if rule == FINITE else f"; {rule}"
        raise ValueError(f"{name} = {value!r} is invalid: must be a real number, not {kind(value)}{extra}")
    if not math.isfinite(x) or (ok is not None and not ok(x)):
        raise ValueError(f"{name} = {value!r} is invalid: {rule}")
    return x


def positive(value, name: str, unit: str = "") -> float:
    """A finite real number > 0 (``unit`` is named in the message, e.g. "m")."""
    return number(value, name, f"must be a finite number > 0{f' ({unit})' if unit else ''}", lambda x: x > 0)


def nonnegative(value, name: str, unit: str = "") -> float:
    """A finite real number >= 0."""
    return number(value, name, f"must be a finite number >= 0{f' ({unit})' if unit else ''}", lambda x: x >= 0)


def in_range(value, name: str, lo: float, hi: float, what: str = "") -> float:
    """A finite real number in [lo, hi]."""
    return number(value, name, f"must lie in [{lo}, {hi}]{f' ({what})' if what else ''}", lambda x: lo <= x <= hi)


def integer(value, name: str, minimum: int | None = None) -> int:
    """``value`` as an int if it is an integer (Python or numpy, not a bool, not a float such as
    2.0) and >= ``minimum`` when given."""
    if value.__class__ is int and (minimum is None or value >= minimum):
        return value                       # fast path: a Python int that passes (int(value) is value)
    rule = "must be an integer" + ("" if minimum is None else f" >= {minimum}")
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral) or (
            minimum is not None and value < minimum):
        raise ValueError(f"{name} = {value!r} is invalid: {rule}")
    return int(value)


def count(value, name: str, lo: int, hi: int, limit: str | None = None) -> int:
    """A size or loop count: an integer in [``lo``, ``hi``]; ``limit`` names the documented upper
    bound in the message (e.g. "MAX_SAMPLES = 1000000 points"; default: the number)."""
    n = integer(value, name, lo)
    if n > hi:
        raise ValueError(f"{name} = {value!r} is invalid: must be <= {limit or hi}")
    return n


def table(df, name: str, columns=(), what: str = "a pandas DataFrame", hint: str = ""):
    """``df`` if it is a pandas DataFrame holding every one of ``columns``; otherwise a ValueError
    naming ``name``, ``what`` it must be, and the missing columns (``hint`` says where they come from)."""
    import pandas as pd

    if not isinstance(df, pd.DataFrame):
        raise ValueError(f"{name} = {df!r:.80} is invalid: must be {what}, not {kind(df)}")
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise ValueError(f"{name} is invalid: it lacks the column(s) {', '.join(map(repr, missing))}{hint}")
    return df


def vector(x, size: int, name: str, what: str | None = None, *, nonneg: bool = False,
           broadcast: bool = False) -> np.ndarray:
    """``x`` as a finite float vector of ``size`` values (``what`` describes them in the message,
    e.g. "a 3-D point"); with ``broadcast`` a single number fills all ``size`` entries; with
    ``nonneg`` every entry must be >= 0. Strings and bools are refused."""
    if (x.__class__ is np.ndarray and x.dtype is _F64 and x.shape == (size,)
            and math.isfinite(sum(x.tolist())) and not (nonneg and (x < 0).any())):
        return x                           # fast path: what np.asarray(x, dtype=float) returns unchanged
    raw = np.asarray(x)
    if raw.dtype.kind not in "iuf":
        if raw.dtype.kind == "O":        # e.g. a list holding numbers and None: let numpy say
            try:
                raw = np.asarray(x, dtype=float)
            except (TypeError, ValueError):
                raise ValueError(f"{name} = {x!r} is invalid: must be {what or f'{size} real numbers'}") from None
        else:
            got = "bools" if raw.dtype.kind == "b" else "text" if raw.dtype.kind in "US" else str(raw.dtype)
            raise ValueError(f"{name} = {x!r} is invalid: must be {what or f'{size} real numbers'}, not {got}")
    arr = np.asarray(raw, dtype=float)
    if broadcast and arr.ndim == 0:
        arr = np.full(size, float(arr))
    if arr.shape != (size,):
        raise ValueError(f"{name} has shape {arr.shape}: expected {what or f'{size} values'}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} = {arr} is invalid: must be finite (no NaN or inf)")
    if nonneg and np.any(arr < 0):
        raise ValueError(f"{name} = {arr} is invalid: must be >= 0 in every entry")
    return arr


def choice(value, name: str, options: Iterable) -> object:
    """``value`` if it is one of ``options``; ValueError listing them otherwise."""
    options = tuple(options)
    if isinstance(value, (bool, np.bool_)) or value not in options:
        raise ValueError(f"{name} = {value!r} is invalid: must be one of {', '.join(map(str, options))}")
    return value


def seed(value, name: str = "seed") -> int:
    """A seed: an integer >= 0 (Python or numpy; not a bool, not a float, not a string)."""
    return integer(value, name, 0)


def probability(value, name: str) -> float:
    """A finite real number strictly inside (0, 1), e.g. a significance level ``alpha`` (numpy
    floats such as ``np.float32(0.05)`` accepted; bools and strings refused)."""
    return number(value, name, "must lie strictly between 0 and 1", lambda x: 0 < x < 1)


MIN_WORKER_CAP = 2
"""The cap on local worker processes is ``max(MIN_WORKER_CAP, os.cpu_count())``: the default of
two workers is never clamped, a thousand are."""


def workers(value, name: str = "workers") -> int:
    """A local worker-process count: an integer >= 1, capped at ``max(2, os.cpu_count())`` (a larger
    request is clamped, with a logged warning, instead of forking that many processes)."""
    import logging
    import os

    n = integer(value, name, 1)
    cap = max(MIN_WORKER_CAP, os.cpu_count() or 1)
    if n > cap:
        logging.getLogger("hrc").warning("%s = %d clamped to %d (max(2, os.cpu_count())): more processes than cores "
                                         "would not run faster", name, n, cap)
        return cap
    return n


def params(value, name: str = "params"):
    """``value`` if it is an ``hrc.params.Params``; anything else (a dict included) is refused
    naming ``name`` (a dict ``{group: {field: value}}`` is turned into one by ``Params.from_dict``).

    The class is looked up in ``sys.modules``, not imported: this module is the floor every other
    imports, and it imports none of them (a Params exists only once ``hrc.params`` is loaded)."""
    mod = sys.modules.get("hrc.params")
    if mod is not None and isinstance(value, mod.Params):
        return value
    hint = "; build one from a dict with hrc.params.Params.from_dict(d)" if isinstance(value, dict) else ""
    raise ValueError(f"{name} = {value!r:.80} is invalid: must be an hrc.params.Params, not {kind(value)}{hint}")


# --------------------------------------------------------------------------- the door for JSON from outside
MAX_JSON_BYTES = 1_000_000
"""The largest JSON document read from outside (a ``--params`` file, a kept trial, a manifest): a
params.json is about 7 kB, a kept trial about 1 kB."""
MAX_JSON_DEPTH = 16
"""The deepest nesting of arrays and objects accepted (params.json nests 3 deep, the path table 4)."""
MAX_INT_DIGITS = 20
"""The most digits of an integer in JSON from outside (a 64-bit seed has 20)."""
MAX_MESSAGE = 80
"""The most characters of a value echoed in a message (:func:`short`)."""
_JSON_STRINGS = __import__("re").compile(r'"(?:[^"\\]|\\.)*"', __import__("re").S)


def short(value, limit: int = MAX_MESSAGE) -> str:
    """``repr(value)`` cut to ``limit`` characters, for a message that names a value (a million-element
    list or a 10 MB string is not echoed whole)."""
    import reprlib

    r = reprlib.Repr()
    r.maxlist = r.maxtuple = r.maxdict = r.maxset = 8
    r.maxlevel, r.maxstring, r.maxother, r.maxlong = 3, limit, limit, limit
    text = r.repr(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def clip(text: str, limit: int = 200) -> str:
    """``text`` (a message) cut to ``limit`` characters, ending in '...' when cut."""
    text = str(text)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _json_int(text: str) -> int:
    digits = len(text.lstrip("-"))
    if digits > MAX_INT_DIGITS:
        raise ValueError(f"an integer of {digits} digits (at most {MAX_INT_DIGITS})")
    return int(text)


def _json_float(text: str) -> float:
    x = float(text)
    if not math.isfinite(x):
        raise ValueError(f"{clip(text, 30)} is not a finite number (overflows a double)")
    return x


def _json_constant(name: str):
    raise ValueError(f"{name} is not a finite number")


def _nan_only(name: str) -> float:
    if name != "NaN":
        raise ValueError(f"{name} is not a finite number")
    return math.nan


def json_document(data, source: str, max_bytes: int = MAX_JSON_BYTES, max_depth: int = MAX_JSON_DEPTH,
                  allow_nan: bool = False):
    """Parse JSON that comes from outside (a file, a socket): ``data`` as bytes (UTF-8) or str.

    The one door for such JSON: its size (``max_bytes``), its nesting depth (``max_depth``, found
    before parsing, so nothing recurses), integers of at most :data:`MAX_INT_DIGITS` digits, finite
    numbers only (no NaN, Infinity or 1e400). Anything else is a ``ValueError`` that starts with
    ``source`` (the option and the file, e.g. ``"--params p.json"``), says what is allowed, and
    is short. ``allow_nan`` lets NaN through (a kept trial's measure may be one). Returns the parsed
    value (its shape is the caller's to check)."""
    if isinstance(data, (bytes, bytearray, memoryview)):
        data = bytes(data)
        if len(data) > max_bytes:
            raise ValueError(f"{source}: is {len(data)} bytes, more than the {max_bytes} allowed")
        try:
            data = data.decode("utf-8")
        except UnicodeDecodeError as err:
            raise ValueError(f"{source}: is not UTF-8 text (byte {err.start} is {data[err.start]:#04x}); "
                             "save it as UTF-8 JSON") from None
    if not isinstance(data, str):
        raise ValueError(f"{source}: JSON text must be a str or bytes, not {kind(data)}")
    if len(data) > max_bytes:
        raise ValueError(f"{source}: is {len(data)} characters, more than the {max_bytes} allowed")
    depth = 0
    for ch in "".join(ch for ch in _JSON_STRINGS.sub("", data) if ch in "[]{}"):
        depth += 1 if ch in "[{" else -1
        if depth > max_depth:
            raise ValueError(f"{source}: nests arrays or objects more than {max_depth} deep")
    import json

    try:
        return json.loads(data, parse_int=_json_int, parse_float=_json_float,
                          parse_constant=_nan_only if allow_nan else _json_constant)
    except ValueError as err:        # a syntax error (JSONDecodeError), or a number refused above
        raise ValueError(f"{source}: not valid JSON ({clip(err, 120)})") from None
