"""A class's own study: the rows a student's ``hrc play`` session writes, and their analysis.

``hrc play`` (``hrc.play.server``) lets a student be the worker of one condition in the browser; after the
trial it asks the ratings below and writes one row. This module says what a row is, writes and reads
such rows, checks a class's table, and gives each student a Williams order of the four conditions;
:mod:`hrc.play.analysis` runs the chapter-10 pipeline on the rows (``hrc analyze``).

A row has exactly the columns of the synthetic study table (``hrc/assets/study_default.csv``,
:data:`STUDY_COLUMNS`, same names, same order), then the package's four ratings
(:data:`RATING_COLUMNS`) and ``player``:

* ``participant`` is the player's name (a string; the synthetic study numbers its participants);
* ``order`` is the 1-based position of the condition in the player's ``sequence`` (e.g.
  ``"C1-C2-C4-C3"``, from :func:`class_orders`); ``trial_seed`` seeds the trial's noise;
* the identification columns ``a_hat``, ``b_hat``, ``c_hat`` (eq. (20)'s coefficients used by the
  trust MPC) and ``T_min`` hold what the play session used, NaN when it used none (C1, C2, or the
  package defaults not identified on this player); ``wheel_style`` is ``""`` (a human turns the wheel,
  no simulated style);
* the measures come from ``hrc.trial.loop.TrialResult.measures`` (the same function computes them for
  the synthetic worker);
* ``workload_tlx``, ``trust_jian``, ``usability_ibm`` hold the published instruments' scores when the
  player filled them on paper, NaN otherwise (:data:`INSTRUMENTS`);
* the ratings are the package's own four questions, integers 1..7 (:data:`RATINGS`); they are not
  the published instruments and are never compared with the paper's numbers.
"""
from __future__ import annotations

import math
import os
import re
import tempfile
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from .. import _checks
from ..conditions import CONDITIONS
from ..study import resume

# --------------------------------------------------------------------------- the columns
STUDY_COLUMNS = (
    "participant", "condition", "order", "sequence", "trial_seed", "a_hat", "b_hat", "c_hat", "T_min", "wheel_style",
    "finished", "v_avg", "assembly_time_s", "robot_time_s", "wheel_changes", "wait_human_s", "wait_robot_s", "rms_sync",
    "safety_stops", "time_stopped_s", "time_worried_s", "time_bored_s", "min_distance_m", "mean_trust",
    "mpc_solve_ms_median", "mpc_fallbacks", "trust_slack_ticks", "trust_binding_share", "trust_relaxed_share",
    "mocap_dropped_frames", "n_events", "wall_time_s",
    "workload_tlx", "trust_jian", "usability_ibm",
)
"""The columns of the synthetic study table (``hrc/assets/study_default.csv``), in its order."""

IDENTIFICATION = ("a_hat", "b_hat", "c_hat", "T_min", "wheel_style")
"""Per-participant columns of the study table that a play session fills when it knows them."""

COUNT_MEASURES = ("wheel_changes", "safety_stops", "mpc_fallbacks", "trust_slack_ticks", "mocap_dropped_frames",
                  "n_events")
"""Measures that count things (integers >= 0)."""
MEASURE_COLUMNS = STUDY_COLUMNS[STUDY_COLUMNS.index("finished"):STUDY_COLUMNS.index("workload_tlx")]
"""The measures a row takes from ``TrialResult.measures`` (``finished`` .. ``wall_time_s``)."""


@dataclass(frozen=True)
class Rating:
    """One of the package's post-condition questions: answered with an integer ``lo``..``hi``."""

    name: str
    column: str
    question: str
    low: str        # what ``lo`` means
    high: str       # what ``hi`` means
    lo: int = 1
    hi: int = 7

    def __post_init__(self):
        lo = _checks.integer(self.lo, "Rating.lo")
        hi = _checks.integer(self.hi, "Rating.hi")
        if hi <= lo:                                        # an answer range of at least two values
            raise ValueError(f"Rating.hi = {hi} is invalid: must be > Rating.lo = {lo}")

RATINGS = {
    "effort": Rating("effort", "rating_effort",
                     "How hard did you have to work to keep up with the task in this condition?",
                     "hardly any work at all", "as hard as I possibly could"),
    "rushed": Rating("rushed", "rating_rushed",
                     "How much did you feel hurried by the robot or the task?",
                     "never hurried; I set my own pace", "hurried the whole time"),
    "trust": Rating("trust", "rating_trust",
                    "How much did you rely on the robot to do its part safely and well?",
                    "not at all; I kept watching it", "completely; I could forget about it"),
    "ease": Rating("ease", "rating_ease",
                   "How easy was it to work with the robot in this condition?",
                   "very awkward", "effortless"),
}
"""The package's own four ratings after each condition (our wording; 1..7). Not a published
instrument: they give a class quick within-subject contrasts, and are analysed like the paper's
measures but never set beside the paper's numbers."""
RATING_COLUMNS = tuple(r.column for r in RATINGS.values())


@dataclass(frozen=True)
class InstrumentScore:
    """A published instrument's score, filled on paper and typed in: the study table's ``column``,
    the score's range ``lo``..``hi`` (those of ``hrc.study.questionnaires.QUESTIONNAIRES``) and how it is scored."""

    column: str
    name: str
    lo: float
    hi: float
    scoring: str

    def __post_init__(self):
        lo = _checks.number(self.lo, "InstrumentScore.lo")
        _checks.number(self.hi, "InstrumentScore.hi", f"must be finite and > InstrumentScore.lo = {lo}", lambda x: x > lo)

def _instruments() -> dict:
    try:
        from ..study.questionnaires import QUESTIONNAIRES
    except ImportError:                 # before hrc.study.design was split (the shim there still finds it)
        from ..study.design import QUESTIONNAIRES

    how = {"workload": "the unweighted mean of the six subscales (raw TLX), each 0-100 in steps of 5",
           "trust": "the mean of the 12 items after reversing items 1-5 (8 - x)",
           "usability": "the mean of the 19 items, 7 = strongly agree"}
    return {q.column: InstrumentScore(q.column, q.name, float(q.lo), float(q.hi), how[key])
            for key, q in QUESTIONNAIRES.items()}


INSTRUMENTS = _instruments()
"""Optional published-instrument scores by study-table column: raw NASA-TLX 0-100 -> ``workload_tlx``,
Jian et al. trust 1-7 -> ``trust_jian``, IBM CSUQ 1-7 -> ``usability_ibm`` (ranges from
``hrc.study.questionnaires.QUESTIONNAIRES``, the instruments the synthetic study scores)."""

ROW_COLUMNS = STUDY_COLUMNS + RATING_COLUMNS + ("player",)
"""The columns of a classroom row, in order."""

_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]{0,39}")
NAME_RULE = "must be 1-40 letters, digits, '_' or '-' (ASCII), starting with a letter or digit"


# --------------------------------------------------------------------------- checks
def check_name(name, what: str = "player") -> str:
    """A player's name, also used in file names: 1-40 ASCII letters, digits, '_' or '-'."""
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise ValueError(f"{what} = {name!r} is invalid: {NAME_RULE}")
    return name


def _sequence(sequence, condition: str, order: int) -> str:
    parts = sequence.split("-") if isinstance(sequence, str) else None
    if parts is None or sorted(parts) != sorted(CONDITIONS):
        raise ValueError(f"sequence = {sequence!r} is invalid: must name each of {', '.join(CONDITIONS)} once, "
                         "joined by '-' (e.g. 'C1-C2-C4-C3')")
    if parts[order - 1] != condition:
        raise ValueError(f"order = {order} is invalid: position {order} of sequence {sequence!r} is {parts[order - 1]}, "
                         f"not condition {condition}")
    return sequence


def _measures(measures, condition: str) -> dict:
    if not isinstance(measures, dict):
        raise ValueError(f"measures = {measures!r:.80} is invalid: must be a dict (hrc.trial.loop.TrialResult.measures)")
    missing = [k for k in MEASURE_COLUMNS if k not in measures]
    if missing:
        raise ValueError(f"measures is invalid: lacks {', '.join(missing)} (expected hrc.trial.loop.TrialResult.measures)")
    if "condition" in measures and measures["condition"] != condition:
        raise ValueError(f"measures['condition'] = {measures['condition']!r} is invalid: the row is for condition "
                         f"{condition}")
    out = {}
    for k in MEASURE_COLUMNS:
        v = measures[k]
        if k == "finished":
            if not isinstance(v, (bool, np.bool_)):
                raise ValueError(f"measures['finished'] = {v!r} is invalid: must be True or False")
            out[k] = bool(v)
        elif k in COUNT_MEASURES:
            out[k] = _checks.integer(v, f"measures[{k!r}]", 0)
        else:
            out[k] = _checks.nonnegative(v, f"measures[{k!r}]")
    return out


def _ratings(ratings) -> dict:
    if not isinstance(ratings, dict):
        raise ValueError(f"ratings = {ratings!r:.80} is invalid: must be a dict with {', '.join(RATINGS)}")
    extra = [k for k in ratings if k not in RATINGS]
    missing = [k for k in RATINGS if k not in ratings]
    if extra or missing:
        raise ValueError(f"ratings = {ratings!r} is invalid: must hold exactly {', '.join(RATINGS)}"
                         + (f"; missing {', '.join(missing)}" if missing else "")
                         + (f"; unknown {', '.join(map(str, extra))}" if extra else ""))
    out = {}
    for k, r in RATINGS.items():
        v = _checks.integer(ratings[k], f"ratings[{k!r}]")
        if not r.lo <= v <= r.hi:
            raise ValueError(f"ratings[{k!r}] = {v!r} is invalid: must be an integer {r.lo}..{r.hi}")
        out[r.column] = v
    return out


def _instrument_scores(instruments) -> dict:
    out = {c: math.nan for c in INSTRUMENTS}
    if instruments is None:
        return out
    if not isinstance(instruments, dict):
        raise ValueError(f"instruments = {instruments!r:.80} is invalid: must be None or a dict with some of "
                         f"{', '.join(INSTRUMENTS)}")
    for k, v in instruments.items():
        if k not in INSTRUMENTS:
            raise ValueError(f"instruments[{k!r}] is invalid: the instruments are {', '.join(INSTRUMENTS)}")
        if v is None:
            continue
        ins = INSTRUMENTS[k]
        out[k] = _checks.in_range(v, f"instruments[{k!r}]", ins.lo, ins.hi, ins.name)
    return out


def _identification(identification: dict) -> dict:
    unknown = [k for k in identification if k not in IDENTIFICATION]
    if unknown:
        raise ValueError(f"make_row() got unknown field(s) {', '.join(unknown)}: the identification fields are "
                         f"{', '.join(IDENTIFICATION)}")
    out = {}
    for k in IDENTIFICATION[:4]:
        v = identification.get(k)
        out[k] = math.nan if v is None or (isinstance(v, float) and math.isnan(v)) else _checks.number(v, k)
    style = identification.get("wheel_style", "")
    if not isinstance(style, str):
        raise ValueError(f"wheel_style = {style!r} is invalid: must be a string ('' for a human player)")
    out["wheel_style"] = style
    return out


# --------------------------------------------------------------------------- rows
def make_row(measures: dict, *, player: str, condition: str, order: int, sequence: str, trial_seed: int,
             ratings: dict, instruments: dict | None = None, **identification) -> dict:
    """One classroom row (a dict with :data:`ROW_COLUMNS`, in order) from a played trial.

    ``measures`` is ``hrc.trial.loop.TrialResult.measures``; ``player`` the student's name (also the row's
    ``participant``); ``condition`` one of C1..C4, in position ``order`` (1-based) of ``sequence``
    (e.g. ``"C1-C2-C4-C3"``); ``trial_seed`` the trial's seed; ``ratings`` the four answers by name
    (:data:`RATINGS`, integers 1..7); ``instruments`` optional paper scores by column
    (:data:`INSTRUMENTS`), NaN when absent; ``identification`` optional ``a_hat``, ``b_hat``,
    ``c_hat``, ``T_min`` (NaN when not given) and ``wheel_style`` (``""``). Every field is checked;
    a bad one raises ValueError naming it."""
    player = check_name(player, "player")
    condition = _checks.choice(condition, "condition", CONDITIONS)
    order = _checks.integer(order, "order", 1)
    if order > len(CONDITIONS):
        raise ValueError(f"order = {order} is invalid: must be an integer 1..{len(CONDITIONS)}")
    sequence = _sequence(sequence, condition, order)
    trial_seed = _checks.seed(trial_seed, "trial_seed")
    m = _measures(measures, condition)
    r = _ratings(ratings)
    ins = _instrument_scores(instruments)
    ident = _identification(identification)
    row = {"participant": player, "condition": condition, "order": order, "sequence": sequence,
           "trial_seed": trial_seed, **ident, **m, **ins, **r, "player": player}
    return {c: row[c] for c in ROW_COLUMNS}


def row_filename(row: dict) -> str:
    """``<player>_<condition>.csv``."""
    if not isinstance(row, dict) or "player" not in row or "condition" not in row:
        raise ValueError(f"row = {row!r:.80} is invalid: must be a dict with 'player' and 'condition' "
                         "(a row from hrc.play.classroom.make_row)")
    return f"{row['player']}_{row['condition']}.csv"


def write_row(out_dir, row: dict) -> Path:
    """Write ``row`` (from :func:`make_row`) to ``out_dir/<player>_<condition>.csv`` atomically (a temp
    file in the same folder, then ``os.replace``): a reader never sees half a file. The folder is
    created; a file of the same player and condition is replaced. Returns the path."""
    if not isinstance(row, dict) or tuple(row) != ROW_COLUMNS:
        raise ValueError("row is invalid: must be a dict from hrc.play.classroom.make_row (the columns of ROW_COLUMNS, in order)")
    check_name(row["player"], "row['player']")
    _checks.choice(row["condition"], "row['condition']", CONDITIONS)
    if isinstance(out_dir, str) and not out_dir.strip():
        raise ValueError("out_dir = '' is invalid: must name a folder")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ValueError(f"out_dir = {str(out)!r} is invalid: it exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    path = out / row_filename(row)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=out)
    try:
        with os.fdopen(fd, "w", newline="") as fh:
            pd.DataFrame([row], columns=list(ROW_COLUMNS)).to_csv(fh, index=False)
            os.fchmod(fh.fileno(), resume.file_mode())    # the user's umask, not mkstemp's 0600
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


_TEXT = {"participant": str, "player": str, "condition": str, "sequence": str, "wheel_style": str}


def _files(paths) -> list[Path]:
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    if not isinstance(paths, Iterable):
        raise ValueError(f"paths = {paths!r:.80} is invalid: must be a file, a folder or a list of them")
    files = []
    for p in paths:
        p = Path(p)
        if p.is_dir():
            found = sorted(q for q in p.glob("*.csv") if q.is_file())
            if not found:
                raise ValueError(f"paths: folder {str(p)!r} holds no .csv rows")
            files.extend(found)
        elif p.is_file():
            files.append(p)
        else:
            raise ValueError(f"paths: {str(p)!r} is invalid: no such file or folder")
    if not files:
        raise ValueError("paths is invalid: no files given")
    return files


def read_rows(paths) -> pd.DataFrame:
    """The rows in ``paths`` (files and/or folders of ``*.csv`` rows, as :func:`write_row` writes them)
    as one table with :data:`ROW_COLUMNS`, sorted by participant and condition. A file without those
    columns is refused naming it. The table is not checked for balance: :func:`check_class_table`
    does that."""
    frames = []
    for f in _files(paths):
        try:
            df = pd.read_csv(f, dtype=_TEXT, keep_default_na=True)
        except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as e:
            raise ValueError(f"{f}: is not a CSV table of classroom rows ({type(e).__name__}: {e})") from None
        if tuple(df.columns) != ROW_COLUMNS:
            missing = [c for c in ROW_COLUMNS if c not in df.columns]
            extra = [c for c in df.columns if c not in ROW_COLUMNS]
            raise ValueError(f"{f}: is not a classroom row file: "
                             + (f"missing column(s) {', '.join(missing)}" if missing else "")
                             + ("; " if missing and extra else "")
                             + (f"unexpected column(s) {', '.join(map(str, extra))}" if extra else "")
                             + ("columns out of order" if not missing and not extra else ""))
        df["wheel_style"] = df["wheel_style"].fillna("")
        frames.append(df)
    out = pd.concat(frames, ignore_index=True)
    return out.sort_values(["participant", "condition"], kind="stable").reset_index(drop=True)


def class_orders(names) -> dict[str, tuple[str, ...]]:
    """Each student's order of C1..C4: the rows of ``hrc.study.design``'s Williams square in turn (student i
    gets row ``i mod 4``), so with a multiple of 4 students every condition is played equally often
    in every position and every condition follows every other equally often. ``names`` are unique
    player names (:func:`check_name`), at least 2."""
    from ..study.design import condition_orders

    if isinstance(names, str) or not isinstance(names, Iterable):
        raise ValueError(f"names = {names!r:.80} is invalid: must be a list of player names")
    names = [check_name(n, "names[]") for n in names]
    if len(names) < 2:
        raise ValueError(f"names = {names!r} is invalid: a within-subject class needs at least 2 players")
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError(f"names is invalid: {', '.join(dup)} given more than once")
    return dict(zip(names, condition_orders(len(names))))


# --------------------------------------------------------------------------- a class's table
def _where(df: pd.DataFrame, mask) -> str:
    who = (df.loc[mask, "player"].astype(str) + "/" + df.loc[mask, "condition"].astype(str)).tolist()
    return ", ".join(who[:6]) + (" ..." if len(who) > 6 else "")


def check_class_table(df: pd.DataFrame) -> pd.DataFrame:
    """Check a class's table (:func:`read_rows`) before any statistics and return it sorted by player
    and condition. Refused, with the rule and the rows named: not a DataFrame; a missing column; an
    unknown condition or a bad player name; a player and condition given twice; fewer than 2 players;
    a player missing a condition; a player whose rows disagree on ``sequence`` or whose ``order`` is
    not the condition's position in it; a non-finite or negative measure; a rating that is not an
    integer 1..7; an instrument score outside its range (an instrument nobody filled, or filled for some
    rows and not others, is left out of the analysis: :func:`partly_filled`)."""
    if not isinstance(df, pd.DataFrame):
        raise ValueError(f"df = {type(df).__name__} is invalid: must be a pandas DataFrame of classroom rows "
                         "(hrc.play.classroom.read_rows)")
    missing = [c for c in ROW_COLUMNS if c not in df.columns]
    if missing:
        raise ValueError(f"the class table is incomplete: missing column(s) {', '.join(missing)} "
                         "(rows written by hrc play have them all)")
    df = df[list(ROW_COLUMNS)].copy()
    if len(df) == 0:
        raise ValueError("the class table is empty: no rows")
    for i, name in enumerate(df["player"]):
        check_name(name, f"player (row {i})")
    bad = ~df["condition"].isin(CONDITIONS)
    if bad.any():
        raise ValueError(f"condition has unknown value(s) {sorted(set(map(str, df.loc[bad, 'condition'])))}: "
                         f"must be one of {', '.join(CONDITIONS)}")
    differs = df["participant"].astype(str) != df["player"]
    if differs.any():
        raise ValueError(f"participant must equal player in every row; differs for {_where(df, differs)}")
    _check_balance(df)
    _check_orders(df)
    _check_values(df)
    return df.sort_values(["player", "condition"], kind="stable").reset_index(drop=True)


def partly_filled(df: pd.DataFrame) -> dict:
    """The instruments (column -> whose rows lack it, as text) that a checked class table holds for some
    rows and not others: not analysed until they are filled in (:func:`complete_row`)."""
    _checks.table(df, "df", tuple(INSTRUMENTS), "a class table (hrc.play.classroom.check_class_table)")
    out = {}
    for c in INSTRUMENTS:
        filled = np.isfinite(pd.to_numeric(df[c], errors="coerce").to_numpy(float))
        if filled.any() and not filled.all():
            out[c] = _where(df, ~filled)
    return out


def complete_row(path, instruments: dict) -> Path:
    """Fill in, later, the paper instruments of a row written by ``hrc play`` (a form left blank): the
    row file ``path`` (``NAME_C4.csv``) is read, each score of ``instruments`` (column -> score in its
    range, :data:`INSTRUMENTS`) set, and the row written back atomically. Scores already there are
    replaced. Returns the path."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"path = {str(path)!r} is invalid: no such row file (a NAME_COND.csv of hrc play)")
    df = read_rows([path])
    if len(df) != 1:
        raise ValueError(f"{path}: holds {len(df)} rows, not one (a row file of hrc play)")
    scores = {k: v for k, v in _instrument_scores(instruments).items() if not math.isnan(v)}
    if not scores:
        raise ValueError(f"instruments = {_checks.short(instruments)} is invalid: give at least one score of "
                         f"{', '.join(INSTRUMENTS)}")
    row = {c: df[c].iloc[0] for c in ROW_COLUMNS}
    for c in ("order", "trial_seed", *RATING_COLUMNS, *COUNT_MEASURES):
        row[c] = int(row[c])
    row["finished"] = bool(row["finished"])
    row.update(scores)
    if path.name != row_filename(row):
        raise ValueError(f"{path}: its row is {row_filename(row)}, not {path.name}")
    return write_row(path.parent, row)


def _check_balance(df: pd.DataFrame) -> None:
    """No player and condition twice, at least 2 players, each in all four conditions."""
    dup = df.duplicated(["player", "condition"], keep=False)
    if dup.any():
        raise ValueError(f"the class table is unbalanced: player/condition given more than once: {_where(df, dup)} "
                         "(remove the extra rows)")
    players = sorted(df["player"].unique())
    if len(players) < 2:
        raise ValueError(f"the class table has {len(players)} player ({', '.join(players)}): a repeated-measures "
                         "ANOVA needs at least 2 players, each in all four conditions")
    have = df.groupby("player")["condition"].agg(set)
    gaps = [f"{p} lacks {', '.join(c for c in CONDITIONS if c not in have[p])}" for p in players
            if len(have[p]) < len(CONDITIONS)]
    if gaps:
        raise ValueError(f"the class table is unbalanced: every player needs all of {', '.join(CONDITIONS)}; "
                         + "; ".join(gaps[:6]) + (" ..." if len(gaps) > 6 else ""))


def _check_orders(df: pd.DataFrame) -> None:
    """One sequence per player; each row's order is its condition's place in that sequence."""
    for p, g in df.groupby("player"):
        seqs = set(g["sequence"])
        if len(seqs) != 1:
            raise ValueError(f"player {p}'s rows disagree on the sequence: {', '.join(sorted(map(str, seqs)))}")
        for r in g.itertuples():
            order = pd.to_numeric(pd.Series([r.order]), errors="coerce").iloc[0]
            try:
                if not (np.isfinite(order) and float(order).is_integer() and 1 <= order <= len(CONDITIONS)):
                    raise ValueError(f"order = {r.order!r} is invalid: must be an integer 1..{len(CONDITIONS)}")
                _sequence(r.sequence, r.condition, int(order))
            except ValueError as e:
                raise ValueError(f"player {p}, condition {r.condition}: {e}") from None


MAX_MEASURE = 1e6
"""The largest value a row's measure may hold (a trial's longest time is its max_time, at most an hour =
3600 s; counts such as safety_stops stay far below): 1e308 in a row is refused at the door, not overflowed
deep in the statistics."""


def _check_values(df: pd.DataFrame) -> None:
    """Measures finite, >= 0 and <= MAX_MEASURE, ratings integers 1..7, instruments in range (in place).
    An instrument filled for some rows and not others is kept as it is: the analysis leaves it out and
    says whose rows lack it (:func:`partly_filled`; :func:`complete_row` fills one in later)."""
    for c in MEASURE_COLUMNS:
        if c == "finished":
            if not df[c].isin([True, False]).all():
                raise ValueError(f"finished must be True or False in every row; not so for {_where(df, ~df[c].isin([True, False]))}")
            continue
        v = pd.to_numeric(df[c], errors="coerce")
        with np.errstate(over="ignore", invalid="ignore"):
            bad = ~np.isfinite(v.to_numpy(float)) | (v < 0).to_numpy() | (v > MAX_MEASURE).to_numpy()
        if bad.any():
            raise ValueError(f"measure {c} must be a finite number in [0, {MAX_MEASURE:g}] in every row; "
                             f"not so for {_where(df, bad)}")
        df[c] = v
    for c in RATING_COLUMNS:
        v = pd.to_numeric(df[c], errors="coerce").to_numpy(float)
        bad = ~np.isfinite(v) | (v != np.round(v)) | (v < 1) | (v > 7)
        if bad.any():
            raise ValueError(f"rating {c} must be an integer 1..7 in every row; not so for {_where(df, bad)}")
        df[c] = v.astype(int)
    for c, ins in INSTRUMENTS.items():
        v = pd.to_numeric(df[c], errors="coerce").to_numpy(float)
        filled = np.isfinite(v)
        if filled.any() and ((v[filled] < ins.lo) | (v[filled] > ins.hi)).any():
            raise ValueError(f"instrument {c} must lie in [{ins.lo:g}, {ins.hi:g}] ({ins.name}); not so for "
                             f"{_where(df, (v < ins.lo) | (v > ins.hi))}")
        df[c] = v
