"""Keeping finished trials, so that an interrupted study or power analysis loses nothing.

A :class:`TrialStore` is a folder with one JSON file per finished trial (``P03_C2.json``: the
trial's measures, in their order) and ``manifest.json``, the arguments that determine every trial
(sample size, seeds, order, a hash of the parameters, the trial function). Each file is written
atomically as its trial completes (a temporary file in the same folder, then ``os.replace``), so a
trial file is either whole or absent. Opened again with the same manifest, the store hands back the
kept trials and the run does only the missing ones; opened with a different manifest it refuses,
naming the first argument that differs (:class:`ManifestMismatch`).

Kept trials are verified on reading (issue 31). Each file holds, beside the measures, what
determines its trial: the manifest's fingerprint (:func:`fingerprint`), the trial's key and its
identity (participant, condition, seed, as the caller gives them). A file that is not JSON, is JSON
of another shape, belongs to another run, to another trial or to another condition is named in a
warning (logger ``hrc``) and run again; nothing else is touched, so nothing valid is lost. A
manifest that cannot be read is refused naming the file. The manifest is written with the first
kept trial, not before: a command refused before any trial ran leaves nothing behind.

Floats round-trip exactly: JSON holds Python floats as ``repr`` does (the shortest string that reads
back as the same double), and a run that keeps its trials builds its table from the records as
read back, so a resumed run's table equals an uninterrupted one byte for byte.
"""
from __future__ import annotations

import functools
import hashlib
import json
import logging
import os
import re
import tempfile
from collections.abc import Callable
from pathlib import Path

from .. import _checks

MANIFEST = "manifest.json"
"""The file of a store that holds the arguments its trials were run with."""
FORMAT = "hrc.study.resume/2"
"""The ``format`` of a kept trial file: ``{"format", "manifest_sha256", "key", "identity", "measures"}``."""
_LOG = logging.getLogger("hrc")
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


def file_mode() -> int:
    """The mode a new file gets from the user's umask (0o666 & ~umask): what ``open()`` would give it.
    (``tempfile.mkstemp`` makes 0600 files; a row or a kept trial is not a secret.)"""
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o666 & ~mask


def write_atomic(path: Path, text: str | bytes) -> None:
    """Write ``text`` (str as UTF-8, or bytes) to ``path`` whole or not at all (temporary file beside
    it, fsync, ``os.replace``), with the mode of the user's umask (:func:`file_mode`); the temporary
    file is removed however this ends (an error, Ctrl-C, SIGTERM through ``hrc``'s handler)."""
    if not isinstance(path, (str, os.PathLike)) or not str(path).strip():
        raise ValueError(f"path = {path!r} is invalid: must name a file (a non-empty path)")
    if not isinstance(text, (str, bytes)):
        raise ValueError(f"text = {text!r:.60} is invalid: must be a str or bytes")
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(text.encode("utf-8") if isinstance(text, str) else text)
            fh.flush()
            os.fsync(fh.fileno())
            os.fchmod(fh.fileno(), file_mode())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def describe(fn: Callable) -> str:
    """A stable name of a trial function for a manifest: ``module.qualname``, with a
    ``functools.partial``'s arguments (``hrc.trial.loop.run_trial(max_time=1.0)``)."""
    if not callable(fn):
        raise ValueError(f"fn = {fn!r:.60} is invalid: must be a function like hrc.trial.loop.run_trial")
    if isinstance(fn, functools.partial):
        args = [repr(a) for a in fn.args] + [f"{k}={v!r}" for k, v in sorted(fn.keywords.items())]
        return f"{describe(fn.func)}({', '.join(args)})"
    kind = fn if hasattr(fn, "__qualname__") else type(fn)
    return f"{getattr(kind, '__module__', '?')}.{getattr(kind, '__qualname__', repr(kind))}"


def params_hash(params) -> str:
    """sha256 of ``Params.to_json()``: any parameter changed changes it."""
    params = _checks.params(params, "params")
    return hashlib.sha256(params.to_json().encode("utf-8")).hexdigest()


def fingerprint(manifest: dict) -> str:
    """sha256 of a manifest (its JSON with sorted keys): what every kept trial of its run carries."""
    if not isinstance(manifest, dict) or not manifest:
        raise ValueError(f"manifest = {manifest!r:.60} is invalid: must be a non-empty dict of the run's arguments")
    return hashlib.sha256(json.dumps(manifest, sort_keys=True).encode("utf-8")).hexdigest()


def _read_json(path: Path, what: str):
    """A kept file's JSON through the one door (``hrc._checks.json_document``); OSError named too."""
    try:
        data = path.read_bytes()
    except OSError as err:
        raise ValueError(f"{path}: cannot be read ({err.strerror or type(err).__name__})") from None
    return _checks.json_document(data, f"{what} {path}", allow_nan=True)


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
        self.sha256 = fingerprint(self.manifest)
        path = self.folder / MANIFEST
        if path.exists():
            kept = _read_json(path, "the manifest")
            if not isinstance(kept, dict) or not kept:
                raise ValueError(f"{path} is not a manifest of kept trials (a JSON object of the run's arguments), "
                                 f"it holds {_checks.kind(kept)}: delete {self.folder} to start over, or use "
                                 "another folder")
            for key in [*kept, *(k for k in self.manifest if k not in kept)]:
                if kept.get(key) != self.manifest.get(key):
                    raise ManifestMismatch(self.folder, key, kept.get(key), self.manifest.get(key))
        elif self.count():
            raise ValueError(f"{self.folder} holds trial files but no {MANIFEST}: they cannot be matched to "
                             "this run's arguments; use another folder")
        # no manifest yet: it is written with the first kept trial (save), so a refused run leaves nothing

    def view(self, prefix: str) -> TrialStore:
        """The part of this store whose keys start with ``prefix`` (same folder and manifest)."""
        part = object.__new__(TrialStore)
        part.folder, part.manifest, part.prefix = self.folder, self.manifest, self.prefix + _check_key(prefix, "prefix")
        part.sha256 = self.sha256
        return part

    def path(self, key: str) -> Path:
        """The file of trial ``key``."""
        if key == "":
            raise ValueError("key = '' is invalid: must name a trial, e.g. P03_C2")
        return self.folder / f"{self.prefix}{_check_key(key)}.json"

    def load(self, key: str, identity: dict | None = None) -> dict | None:
        """The kept record of trial ``key``, or None when it has not finished, or when its file is not
        a kept trial of this run, of this key and of this ``identity`` (then a warning names the file
        and why, and the trial runs again)."""
        path = self.path(key)
        if not path.exists():
            return None
        why = self._problem(path, key, _identity(identity))
        if why is None:
            return self._measures
        _LOG.warning("%s is not a kept trial of this run (%s): it is run again", path, why)
        return None

    def _problem(self, path: Path, key: str, identity: dict) -> str | None:
        """Why the file ``path`` is not the kept trial ``key`` of this run (None: it is; its measures
        are then in ``self._measures``)."""
        try:
            doc = _read_json(path, "kept trial")
        except ValueError as err:
            return str(err).split(": ", 1)[-1]
        if not isinstance(doc, dict) or doc.get("format") != FORMAT:
            return f"not a {FORMAT} record: {_checks.kind(doc)}" + ("" if not isinstance(doc, dict) else
                                                                     f" with format {doc.get('format')!r}")
        if doc.get("manifest_sha256") != self.sha256:
            return "it was kept by a run with other arguments (manifest fingerprint differs)"
        if doc.get("key") != self.prefix + key:
            return f"it holds trial {_checks.short(doc.get('key'), 40)}, not {self.prefix + key}"
        if doc.get("identity") != identity:
            return f"its trial was {_checks.short(doc.get('identity'), 120)}, not {_checks.short(identity, 120)}"
        measures = doc.get("measures")
        if not isinstance(measures, dict) or not measures or not all(isinstance(k, str) for k in measures):
            return "its measures are not a JSON object"
        bad = [k for k, v in measures.items() if not (v is None or isinstance(v, (bool, int, float, str)))]
        if bad:
            return f"measure {_checks.short(bad[0], 40)} is not a number, a bool or a string"
        if "condition" in identity and "condition" in measures and measures["condition"] != identity["condition"]:
            return f"its measures are of condition {_checks.short(measures['condition'], 20)}, not {identity['condition']}"
        self._measures = measures
        return None

    def save(self, key: str, record: dict, identity: dict | None = None) -> dict:
        """Keep ``record`` as trial ``key`` of ``identity`` (atomically, with this run's fingerprint);
        returns it as it reads back. The first save writes the manifest."""
        if not isinstance(record, dict):
            raise ValueError(f"record = {record!r:.60} is invalid: must be a dict of the trial's measures")
        path = self.path(key)
        doc = {"format": FORMAT, "manifest_sha256": self.sha256, "key": self.prefix + key,
               "identity": _identity(identity), "measures": record}
        text = json.dumps(doc, allow_nan=True)
        self.folder.mkdir(parents=True, exist_ok=True)
        if not (self.folder / MANIFEST).exists():
            write_atomic(self.folder / MANIFEST, json.dumps(self.manifest, indent=2) + "\n")
        write_atomic(path, text + "\n")
        return json.loads(text)["measures"]

    def count(self) -> int:
        """Trials kept in this part of the store."""
        return count_kept(self.folder, self.prefix)


def _identity(identity) -> dict:
    """A trial's identity as it reads back from JSON (participant, condition, seed...; {} when not given)."""
    if identity is None:
        return {}
    if not isinstance(identity, dict):
        raise ValueError(f"identity = {identity!r:.60} is invalid: must be a dict (participant, condition, seed) or None")
    return json.loads(json.dumps(identity))


def count_kept(folder: str | Path, prefix: str = "") -> int:
    """Finished trials kept in ``folder`` (0 when it does not exist)."""
    folder = _check_folder(folder, "folder")
    _check_key(prefix, "prefix")
    if not folder.is_dir():
        return 0
    return sum(1 for p in folder.glob(f"{prefix}*.json") if p.name != MANIFEST)


def trial_key(participant: int, condition: str) -> str:
    """The file name (without .json) of a participant's trial in a condition: ``P03_C2``."""
    from ..conditions import CONDITIONS

    participant = _checks.integer(participant, "participant", 0)
    return f"P{participant:02d}_{_checks.choice(condition, 'condition', CONDITIONS)}"
