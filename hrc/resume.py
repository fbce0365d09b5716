"""Keeping finished trials, so that an interrupted study or power analysis loses nothing.

A :class:`TrialStore` is a folder with one JSON file per finished trial (``P03_C2.json``: the
trial's measures, in their order) and ``manifest.json``, the arguments that determine every trial
(sample size, seeds, order, a hash of the parameters, the trial function). Each file is written
atomically as its trial completes (a temporary file in the same folder, then ``os.replace``), so a
trial file is either whole or absent. Opened again with the same manifest, the store hands back the
kept trials and the run does only the missing ones; opened with a different manifest it refuses,
naming the first argument that differs (:class:`ManifestMismatch`).

Floats round-trip exactly: JSON holds Python floats as ``repr`` does (the shortest string that reads
back as the same double), and a run that keeps its trials builds its table from the records as
read back, so a resumed run's table equals an uninterrupted one byte for byte.
"""
from __future__ import annotations

import functools
import hashlib
import json
import os
import re
import tempfile
from collections.abc import Callable
from pathlib import Path

from . import _checks

MANIFEST = "manifest.json"
"""The file of a store that holds the arguments its trials were run with."""
_KEY = re.compile(r"[A-Za-z0-9_.-]*")
"""What a trial key or key prefix may hold: a plain file name, no folder separators."""


def _check_key(key, name: str = "key") -> str:
    if not isinstance(key, str) or not _KEY.fullmatch(key) or key.startswith("."):
        raise ValueError(f"{name} = {key!r} is invalid: must be a string of letters, digits, '_', '-' or '.' "
                         "(a file name, not starting with '.')")
    return key


def _check_folder(folder, name: str) -> Path:
    if not isinstance(folder, (str, os.PathLike)) or not str(folder).strip():
        raise ValueError(f"{name} = {folder!r} is invalid: must name a folder (a non-empty path)")
    if Path(folder).exists() and not Path(folder).is_dir():
        raise ValueError(f"{name} = {str(folder)!r} is invalid: it exists and is not a folder")
    return Path(folder)


class ManifestMismatch(ValueError):
    """The store holds trials of a run with other arguments: ``key`` was ``kept``, is ``now``."""

    def __init__(self, folder: Path, key: str, kept, now):
        self.folder, self.key, self.kept, self.now = Path(folder), key, kept, now
        super().__init__(f"{folder} holds the trials of another run: {key} was {kept!r} there and is {now!r} "
                         f"now; rerun with the same arguments to resume, or use another folder")


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` whole or not at all (temporary file beside it, fsync, ``os.replace``)."""
    if not isinstance(path, (str, os.PathLike)) or not str(path).strip():
        raise ValueError(f"path = {path!r} is invalid: must name a file (a non-empty path)")
    if not isinstance(text, str):
        raise ValueError(f"text = {text!r:.60} is invalid: must be a str")
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def describe(fn: Callable) -> str:
    """A stable name of a trial function for a manifest: ``module.qualname``, with a
    ``functools.partial``'s arguments (``hrc.trial.run_trial(max_time=1.0)``)."""
    if not callable(fn):
        raise ValueError(f"fn = {fn!r:.60} is invalid: must be a function like hrc.trial.run_trial")
    if isinstance(fn, functools.partial):
        args = [repr(a) for a in fn.args] + [f"{k}={v!r}" for k, v in sorted(fn.keywords.items())]
        return f"{describe(fn.func)}({', '.join(args)})"
    kind = fn if hasattr(fn, "__qualname__") else type(fn)
    return f"{getattr(kind, '__module__', '?')}.{getattr(kind, '__qualname__', repr(kind))}"


def params_hash(params) -> str:
    """sha256 of ``Params.to_json()``: any parameter changed changes it."""
    params = _checks.params(params, "params")
    return hashlib.sha256(params.to_json().encode("utf-8")).hexdigest()


class TrialStore:
    """One JSON file per finished trial under ``folder`` (created), checked against ``manifest``.

    ``prefix`` names a part of the store (``view``): a power analysis keeps every replicate's trials
    in one folder under one manifest, ``n008_r000_P00_C1.json`` for a trial of replicate 0 at n = 8.
    """

    def __init__(self, folder: str | Path, manifest: dict, prefix: str = "", name: str = "folder"):
        self.folder, self.prefix = _check_folder(folder, name), _check_key(prefix, "prefix")
        if not isinstance(manifest, dict) or not manifest:
            raise ValueError(f"manifest = {manifest!r:.60} is invalid: must be a non-empty dict of the run's arguments")
        self.manifest = json.loads(json.dumps(manifest))        # as it reads back from the file
        self.folder.mkdir(parents=True, exist_ok=True)
        path = self.folder / MANIFEST
        if path.exists():
            kept = json.loads(path.read_text(encoding="utf-8"))
            for key in [*kept, *(k for k in self.manifest if k not in kept)]:
                if kept.get(key) != self.manifest.get(key):
                    raise ManifestMismatch(self.folder, key, kept.get(key), self.manifest.get(key))
        elif self.count():
            raise ValueError(f"{self.folder} holds trial files but no {MANIFEST}: they cannot be matched to "
                             "this run's arguments; use another folder")
        else:
            write_atomic(path, json.dumps(self.manifest, indent=2) + "\n")

    def view(self, prefix: str) -> TrialStore:
        """The part of this store whose keys start with ``prefix`` (same folder and manifest)."""
        part = object.__new__(TrialStore)
        part.folder, part.manifest, part.prefix = self.folder, self.manifest, self.prefix + _check_key(prefix, "prefix")
        return part

    def path(self, key: str) -> Path:
        """The file of trial ``key``."""
        if key == "":
            raise ValueError("key = '' is invalid: must name a trial, e.g. P03_C2")
        return self.folder / f"{self.prefix}{_check_key(key)}.json"

    def load(self, key: str) -> dict | None:
        """The kept record of trial ``key``, or None when it has not finished."""
        path = self.path(key)
        return json.loads(path.read_text(encoding="utf-8")) if path.exists() else None

    def save(self, key: str, record: dict) -> dict:
        """Keep ``record`` as trial ``key`` (atomically); returns it as it reads back."""
        if not isinstance(record, dict):
            raise ValueError(f"record = {record!r:.60} is invalid: must be a dict of the trial's measures")
        text = json.dumps(record, allow_nan=True)
        write_atomic(self.path(key), text + "\n")
        return json.loads(text)

    def count(self) -> int:
        """Trials kept in this part of the store."""
        return count_kept(self.folder, self.prefix)


def count_kept(folder: str | Path, prefix: str = "") -> int:
    """Finished trials kept in ``folder`` (0 when it does not exist)."""
    folder = _check_folder(folder, "folder")
    _check_key(prefix, "prefix")
    if not folder.is_dir():
        return 0
    return sum(1 for p in folder.glob(f"{prefix}*.json") if p.name != MANIFEST)


def trial_key(participant: int, condition: str) -> str:
    """The file name (without .json) of a participant's trial in a condition: ``P03_C2``."""
    from .conditions import CONDITIONS

    participant = _checks.integer(participant, "participant", 0)
    return f"P{participant:02d}_{_checks.choice(condition, 'condition', CONDITIONS)}"
