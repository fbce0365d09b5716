"""The event log of one trial: what happened when (picks, places, safety stops, faults).

Every block of the closed loop (:mod:`hrc.trial.tracking`, :mod:`hrc.trial.sequencer`, :mod:`hrc.trial.speed`,
:class:`hrc.trial.loop.TrialLoop`) appends to the one :class:`Events` of its trial; the trial returns it
as ``TrialResult.events`` (columns ``t`` in s, ``kind``, ``detail``).
"""
from __future__ import annotations

import logging

import pandas as pd

from .. import _checks

log = logging.getLogger("hrc.trial")   # the events are the trial's: logged under its name

__all__ = ["Events"]


class Events:
    """Rows ``(t, kind, detail)``, ``t`` rounded to 0.1 ms."""

    def __init__(self):
        self.rows: list[tuple] = []

    def add(self, t: float, kind: str, detail: str = "") -> None:
        """Append the event ``kind`` (a word such as ``"pick"``) at time ``t`` (s, finite) with its ``detail``."""
        _checks.number(t, "t", "must be a finite time in s")       # fast path for a float
        if not isinstance(kind, str) or not kind:
            raise ValueError(f"kind = {kind!r} is invalid: must be a non-empty string (e.g. 'pick')")
        if not isinstance(detail, str):
            raise ValueError(f"detail = {detail!r:.80} is invalid: must be a string")
        self.rows.append((round(t, 4), kind, detail))
        log.debug("t=%.2f %s %s", t, kind, detail)

    def frame(self) -> pd.DataFrame:
        return pd.DataFrame(self.rows, columns=["t", "kind", "detail"])
