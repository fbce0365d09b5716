"""Trust-based path selection (Section III-A, Section IV-C, Algorithm 2).

A lookup table maps ranges of the average trust ``T_avg`` to a path kind: low trust (poor human
or robot performance, more chance of a collision) selects the conservative ``safe`` path, high
trust the shorter ``efficient`` one. The table is ``params.paths.rows_for(params.mpc.T_min)``:
``(T_low, kind)`` rows sorted by ``T_low``; a row holds from its ``T_low`` (inclusive) to the next
row's (exclusive). By default (``PathSelectionParams.relative``, ``margin`` 0) the split between the
two paths is the participant's own T_min (``params.mpc.T_min``, which the study sets from their
training block): trust lives on each participant's own scale, so the threshold moves with their
floor; a T_avg below it is a clear drop for this participant.

The choice is made **only at the ends of a path** (Algorithm 2, lines 5, 11 and 15): after the
pick at the robot bin (``choose_path_bwd``) and after the place in the shared workspace
(``choose_path_fwd``). ``hrc.trial.sequencer`` calls these functions there and nowhere else, so the robot
never switches paths mid-travel.
"""
from __future__ import annotations

import math

from . import _checks
from .params import DEFAULT, Params


def path_kind(T_avg: float, params: Params = DEFAULT) -> str:
    """The table's path kind for ``T_avg`` (e.g. ``"safe"`` or ``"efficient"``)."""
    t = _checks.number(T_avg, "T_avg", "must be a finite number (an average of trust values; below the table "
                       "the first row holds, above it the last)")
    params = _checks.params(params)
    rows = params.paths.rows_for(params.mpc.T_min)
    kind = rows[0][1]
    for low, k in rows:
        if t >= low:
            kind = k
        else:
            break
    return kind


def choose_path_fwd(T_avg: float, params: Params = DEFAULT) -> str:
    """Key of ``hrc.paths.library`` for the travel shared workspace -> robot bin: ``"fwd_<kind>"``."""
    return f"fwd_{path_kind(T_avg, params)}"


def choose_path_bwd(T_avg: float, params: Params = DEFAULT) -> str:
    """Key of ``hrc.paths.library`` for the travel robot bin -> shared workspace: ``"bwd_<kind>"``."""
    return f"bwd_{path_kind(T_avg, params)}"


def table_frame(params: Params = DEFAULT):
    """The lookup table as a DataFrame (T_avg from, T_avg to, forward path, backward path)."""
    import pandas as pd

    params = _checks.params(params)
    rows = params.paths.rows_for(params.mpc.T_min)
    highs = [r[0] for r in rows[1:]] + [math.inf]
    return pd.DataFrame([{"T_avg from": lo if i else -math.inf, "T_avg below": hi,
                          "forward": f"fwd_{k}", "backward": f"bwd_{k}"}
                         for i, ((lo, k), hi) in enumerate(zip(rows, highs))])
