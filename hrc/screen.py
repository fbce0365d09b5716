"""The information screen of Fig. 9b (Section IV-F): what the robot tells the worker, tick by tick.

It shows the robot's path velocity ``v``, the human and robot progress ``S_H`` and ``S_R``, the
computed trust ``T`` with the robot and human performances ``P_R`` and ``P_H`` behind it, the
robot's face and the current and next parts. Per condition:

* C1 (manual): ``v``, ``S_H``, ``S_R``, as the paper says for manual speed control (Section IV-F).
* C2 (pHRI): the same. The paper does not list C2's screen; we show the states its controller
  uses, and trust is not one of them (the trust simulator serves the integrated conditions, IV-E).
  The log still carries the computed T in every condition.
* C3, C4 (integrated): add ``T``, ``P_R`` and ``P_H``; the paper's discussion (Section VI-C) says
  the human and robot performances were shown to the participants in C3 and C4.
* C4 also shows the face.

``v`` is the speed the robot moves at: 0 during a safety stop (the log's ``stop`` column), while the
log's ``v`` column keeps the speed the MPC (or the wheel) last chose.

The parts (Section V-D) come from the log's ``part_current``/``part_next`` columns when it has
them, otherwise from ``parts_delivered`` and ``robot_phase`` of a :func:`hrc.trial.loop.run_trial` log
(:func:`robot_parts`).

* :func:`info_screen` draws one tick of a trial log as a static matplotlib figure.
* :func:`live_screen` returns an ipywidgets version (a slider over the ticks, or ``update(row)``
  from a running loop) when a person watches the notebook, and falls back to the static figure
  otherwise (:func:`running_as_notebook`), so nbmake, CI and the book build get plain output.
"""
from __future__ import annotations

import io
import os

import numpy as np

from . import _checks, conditions, faces
from .conditions import CONDITIONS  # noqa: F401  (screen.CONDITIONS, re-exported)
from .emotion import EXPRESSIONS
from .params import DEFAULT, Params

LABELS = {"v": "robot velocity v", "S_H": "human progress S_H", "S_R": "robot progress S_R", "T": "trust T",
          "P_R": "robot performance P_R", "P_H": "human performance P_H"}
COLORS = {"v": "#3182bd", "S_H": "#e6550d", "S_R": "#31a354", "T": "#756bb1", "P_R": "#74c476", "P_H": "#fd8d3c"}
ROBOT_PARTS = ("i_drive", "switch_row")
"""The parts the robot fetches, in the order it fetches them for each console (``hrc.cell.sim.PARTS``
without the face plate, which the worker fetches)."""
PART_NAMES = {"i_drive": "I-drive", "switch_row": "switch row", "face_plate": "face plate"}
_STATIC_ENV = ("HRC_STATIC", "PYTEST_CURRENT_TEST", "CI")
ROBOT_PHASES = ("move", "pick", "place", "done")
"""The values of a trial log's ``robot_phase`` column (``hrc.trial.loop.LOG_COLUMNS``)."""


def running_as_notebook() -> bool:
    """``True`` when a person presumably watches: inside an IPython kernel and none of the
    environment variables ``HRC_STATIC``, ``PYTEST_CURRENT_TEST`` (nbmake) or ``CI`` is set.
    """
    if any(os.environ.get(k) for k in _STATIC_ENV):
        return False
    try:
        from IPython import get_ipython
    except ImportError:
        return False
    ip = get_ipython()
    return ip is not None and type(ip).__name__ == "ZMQInteractiveShell"


def quantities(condition: str) -> tuple[str, ...]:
    """What the screen shows under ``condition`` (Section IV-F): ``Condition.screen``."""
    return conditions.get(condition).screen


def shows_face(condition: str) -> bool:
    """Whether the screen shows the robot's face (C4 only): ``Condition.faces``."""
    return conditions.get(condition).faces


def row_at(log, k: int | None = None, t: float | None = None):
    """Row ``k`` of ``log`` (default: the last), or the row nearest to time ``t`` (s); not both."""
    _check_log(log)
    if len(log) == 0:
        raise ValueError("log is empty")
    if t is not None:
        if k is not None:
            raise ValueError(f"k = {k!r} and t = {t!r} are invalid together: give a row k or a time t, not both")
        if "t" not in log.columns:
            raise ValueError("log has no 't' column to look a time up in")
        t = _checks.number(t, "t", "must be a finite time (s)")
        k = int(np.argmin(np.abs(log["t"].to_numpy(float) - t)))
    if k is None:
        k = len(log) - 1
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)):
        raise ValueError(f"k = {k!r} is invalid: must be an integer row index")
    if not -len(log) <= k < len(log):
        raise ValueError(f"k = {k} is out of range for a log of {len(log)} rows")
    return log.iloc[k]


def _check_log(log) -> None:
    import pandas as pd

    if not isinstance(log, pd.DataFrame):
        raise ValueError(f"log = {log!r:.80} is invalid: must be a trial log (a pandas DataFrame, TrialResult.log)")


def _value(row, name: str) -> float:
    if name not in row.index:
        raise ValueError(f"the log has no column {name!r}: the screen needs it")
    return float(row[name])


def _stopped(row) -> bool:
    return "stop" in row.index and bool(row["stop"])


def _shown(row, names) -> dict:
    """The values on the screen: the log's, except ``v`` during a safety stop (log column ``stop``),
    when the robot stands still whatever speed the MPC last chose; the screen then shows 0."""
    vals = {n: _value(row, n) for n in names}
    if _stopped(row) and "v" in vals:
        vals["v"] = 0.0
    return vals


PROGRESS = ("S_H", "S_R")
"""Counted in products: their bars are drawn against the whole task (``N_p`` products), the others
(v, T, P_R, P_H, all in [0, 1]) against 1."""


def _bar(name: str, value: float, params: Params) -> tuple[float, str]:
    """(filled fraction of the bar, its label): progress as a share of the ``N_p`` products."""
    full = params.task.N_p if name in PROGRESS else 1.0
    label = f"{value:.2f}" + (f" of {params.task.N_p}" if name in PROGRESS else "")
    return min(max(value / full, 0.0), 1.0), label


def _hand(row):
    if all(c in row.index for c in ("hand_x", "hand_y", "hand_z")):
        p = np.array([row["hand_x"], row["hand_y"], row["hand_z"]], dtype=float)
        return p if np.isfinite(p).all() else None
    return None


def robot_parts(parts_delivered: int, robot_phase: str = "move", params: Params = DEFAULT) -> tuple[str, str]:
    """(current, next) part of the robot after ``parts_delivered`` deliveries, e.g.
    ``("I-drive, console 1", "switch row, console 1")``; "-" once there is none (all
    ``N_p * r`` delivered, or ``robot_phase`` "done")."""
    if isinstance(parts_delivered, (bool, np.bool_)) or _checks.real_or_none(parts_delivered) is None \
            or int(parts_delivered) != parts_delivered or parts_delivered < 0:
        raise ValueError(f"parts_delivered = {parts_delivered!r} is invalid: must be an integer >= 0")
    _checks.choice(robot_phase, "robot_phase", ROBOT_PHASES)
    total = _checks.params(params).task.N_p * params.task.r

    def name(k):
        if k >= total:
            return "-"
        kind = ROBOT_PARTS[k % len(ROBOT_PARTS)]
        return f"{PART_NAMES[kind]}, console {k // len(ROBOT_PARTS) + 1}"

    k = int(parts_delivered)
    if robot_phase == "done" or k >= total:
        return "-", "-"
    return name(k), name(k + 1)


def _parts(row, params: Params = DEFAULT) -> tuple[str, str]:
    if "part_current" in row.index or "part_next" in row.index:
        cur = str(row["part_current"]) if "part_current" in row.index else "-"
        nxt = str(row["part_next"]) if "part_next" in row.index else "-"
        return cur, nxt
    if "parts_delivered" in row.index:
        return robot_parts(int(row["parts_delivered"]), str(row.get("robot_phase", "move")), params)
    return "-", "-"


def info_screen(log, k: int | None = None, t: float | None = None, condition: str = "C4", fig=None,
                params: Params = DEFAULT):
    """The information screen of Fig. 9b for one tick of ``log``, as a matplotlib ``Figure``.

    Needs columns ``v``, ``S_H``, ``S_R`` (and ``T``, ``P_R``, ``P_H`` in C3 and C4, ``emotion`` in
    C4); uses ``hand_x/y/z`` for the eyes and the parts columns described in the module docstring.
    """
    import matplotlib.pyplot as plt

    condition = conditions.get(condition).name
    params = _checks.params(params)
    row = row_at(log, k, t)
    names = quantities(condition)
    vals = _shown(row, names)
    face = shows_face(condition)
    if fig is None:
        tall = len(names) > 3
        fig = plt.figure(figsize=(9.5, 4.2 if tall else 3.6) if face else (6.5, 4.2 if tall else 3.0))
    gs = fig.add_gridspec(1, 2 if face else 1, width_ratios=[1.1, 1.0] if face else [1.0])
    ax = fig.add_subplot(gs[0, 0])
    y = np.arange(len(names))[::-1]
    ax.barh(y, [1.0] * len(names), color="#eeeeee", height=0.6)
    bars = {n: _bar(n, vals[n], params) for n in names}
    ax.barh(y, [bars[n][0] for n in names], color=[COLORS[n] for n in names], height=0.6)
    for yi, n in zip(y, names):
        ax.text(1.02, yi, bars[n][1], va="center", fontsize=11)
    ax.set_yticks(y, [LABELS[n] + (" (stopped)" if n == "v" and _stopped(row) else "") for n in names])
    ax.set_xlim(0, 1.3)
    ax.set_xticks([0, 0.5, 1.0], ["0", "half", "full"])
    for s in ("top", "right"):
        ax.spines[s].set_visible(False)
    tt = f"t = {float(row['t']):.1f} s" if "t" in row.index else ""
    cur, nxt = _parts(row, params)
    ax.set_title(f"{condition}  {tt}\ncurrent part: {cur}   next: {nxt}", fontsize=10, loc="left")
    if face:
        emo = str(row["emotion"]) if "emotion" in row.index else "happy"
        if emo not in EXPRESSIONS:
            raise ValueError(f"emotion = {emo!r} in the log is invalid: must be one of {EXPRESSIONS}")
        axf = fig.add_subplot(gs[0, 1])
        axf.imshow(faces.face_image(emo, faces.pupil_offset(_hand(row))))
        axf.set_axis_off()
        axf.set_title(f"robot: {emo}", fontsize=11)
    fig.tight_layout()
    return fig


class LiveScreen:
    """ipywidgets version of the screen: call :meth:`update` with a log row (dict or Series)."""

    def __init__(self, condition: str = "C4", params: Params = DEFAULT):
        import ipywidgets as w

        self.condition = conditions.get(condition).name
        self.params = _checks.params(params)
        self.bars = {n: w.FloatProgress(min=0.0, max=1.0, description=n, bar_style="info") for n in quantities(condition)}
        self.labels = {n: w.Label("") for n in self.bars}
        rows = [w.HBox([self.bars[n], self.labels[n]]) for n in self.bars]
        self.parts = w.Label("")
        self.face = w.Image(format="png", width=320) if shows_face(condition) else None
        left = w.VBox([*rows, self.parts])
        self.widget = w.HBox([left, self.face]) if self.face is not None else left

    def update(self, row) -> None:
        import pandas as pd

        if not isinstance(row, (dict, pd.Series)):
            raise ValueError(f"row = {row!r:.80} is invalid: must be a log row (a dict or a pandas Series)")
        row = pd.Series(row) if not isinstance(row, pd.Series) else row
        vals = _shown(row, self.bars)
        for n, bar in self.bars.items():
            bar.value, label = _bar(n, vals[n], self.params)
            self.labels[n].value = label + (" (stopped)" if n == "v" and _stopped(row) else "")
        cur, nxt = _parts(row, self.params)
        self.parts.value = f"current part: {cur}   next: {nxt}"
        if self.face is not None:
            emo = str(row.get("emotion", "happy"))
            img = faces.face_image(emo, faces.pupil_offset(_hand(row))).resize((320, 188))
            buf = io.BytesIO()
            img.save(buf, format="PNG")
            self.face.value = buf.getvalue()


def live_screen(log, condition: str = "C4", k: int | None = None):
    """A slider over the ticks of ``log`` driving a :class:`LiveScreen` when someone watches;
    otherwise (nbmake, CI, book build) the static :func:`info_screen` of tick ``k``.
    """
    _check_log(log)
    if not running_as_notebook():
        return info_screen(log, k=k, condition=condition)
    import ipywidgets as w

    scr = LiveScreen(condition)
    slider = w.IntSlider(min=0, max=len(log) - 1, value=len(log) - 1 if k is None else k, description="tick")
    slider.observe(lambda ch: scr.update(log.iloc[ch["new"]]), names="value")
    scr.update(log.iloc[slider.value])
    return w.VBox([slider, scr.widget])
