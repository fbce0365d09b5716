"""A class's analysis (``hrc analyze``): the chapter-10 pipeline on the rows of :mod:`hrc.play.classroom`.

The rows are checked first (:func:`hrc.play.classroom.check_class_table`); then the repeated-measures
ANOVA with Mauchly's test, the Greenhouse-Geisser correction and partial eta squared, the Bonferroni
post hoc (all through :mod:`hrc.stats`), Fig. 12 and the ratings figure, and the class set beside the
paper and beside the synthetic study.
"""
from __future__ import annotations

import argparse
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pandas as pd

from .. import _checks
from ..conditions import CONDITIONS
from .classroom import INSTRUMENTS, RATINGS, _where, check_class_table, partly_filled, read_rows

OBJECTIVE = {"velocity": "v_avg", "assembly_time": "assembly_time_s"}
"""The paper's two objective measures (name -> column), analysed for every class."""
RATING_MEASURES = {f"rating_{k}": r.column for k, r in RATINGS.items()}
"""The package's four ratings as measures (name -> column); never set beside the paper."""
_INSTRUMENT_NAMES = {"workload_tlx": "workload", "trust_jian": "trust", "usability_ibm": "usability"}


def _check_df(df, name: str = "df") -> None:
    """A class table given to the analysis: a DataFrame with the row columns of :mod:`hrc.play.classroom`
    (what :func:`check_class_table` returns); anything else is named before any statistics."""
    from .classroom import ROW_COLUMNS

    _checks.table(df, name, ROW_COLUMNS, "a pandas DataFrame of classroom rows (hrc.play.classroom.check_class_table)",
                  " (rows written by hrc play have them all)")




def class_measures(df: pd.DataFrame, skipped: dict | None = None) -> dict:
    """What is analysed for a checked class table (name -> column): the paper's objective measures, the
    published instruments somebody filled (all rows, see :func:`check_class_table`), the four ratings;
    less any measure whose F test is undefined (no error variance: e.g. everybody gave every condition
    the same rating), which goes into ``skipped`` (name -> reason) when a dict is given."""
    from .. import stats

    _check_df(df)
    if skipped is not None and not isinstance(skipped, dict):
        raise ValueError(f"skipped = {skipped!r:.80} is invalid: must be a dict (it receives name -> reason) or None")
    present = {_INSTRUMENT_NAMES[c]: c for c in INSTRUMENTS if np.isfinite(df[c].to_numpy(float)).all()}
    out = {}
    for name, col in {**OBJECTIVE, **present, **RATING_MEASURES}.items():
        try:
            stats.wide(df, col)
        except ValueError as e:
            if skipped is not None:
                skipped[name] = str(e)
            continue
        out[name] = col
    return out


def posthoc(df: pd.DataFrame, col: str, alpha: float = 0.05) -> pd.DataFrame:
    """``hrc.stats.posthoc`` of a class's rows: a pair whose paired differences are the same for every
    player (zero variance) is undefined there (T, p_unc and p_bonf NaN, not significant)."""
    from .. import stats

    return stats.posthoc(df, col, alpha=alpha)


def _paper_measures(measures: dict) -> list[str]:
    from ..stats import MEASURES

    return [k for k, c in MEASURES.items() if measures.get(k) == c]


def beside(df: pd.DataFrame, synthetic: pd.DataFrame | None = None, paper: dict | None = None) -> pd.DataFrame:
    """The class beside the synthetic study and the paper, for the paper's measures the class has:
    condition means, F, p (applied), eta2p, the omnibus decision and the Bonferroni-significant pairs.
    Columns: measure, quantity, paper, synthetic, class."""
    from .. import stats
    from ..study import design as study

    _check_df(df)
    synthetic = study.load_default_study() if synthetic is None else synthetic
    paper = stats.load_paper() if paper is None else paper
    rows = []
    for name in _paper_measures(class_measures(df)):
        col, spec = stats.MEASURES[name], paper["measures"][name]
        got = {}
        for who, d in (("synthetic", synthetic), ("class", df)):
            a, s, ph = stats.rm_anova(d, col), stats.condition_summary(d, col), posthoc(d, col)
            sig = "; ".join(f"{r.A}-{r.B}" for r in ph.itertuples() if r.significant) or "none"
            got[who] = {**{f"mean {c}": float(s.loc[c, "mean"]) for c in CONDITIONS}, "n": int(a["n"]),
                        "F": a["F"], "p (applied)": a["p"], "eta2p": a["eta2p"], "omnibus significant": a["significant"],
                        "Bonferroni pairs significant": sig}
        pap = {**{f"mean {c}": spec["mean"].get(c) for c in CONDITIONS}, "n": paper.get("n_participants"),
               "F": spec["F"], "p (applied)": spec["p"], "eta2p": spec["eta2p"], "omnibus significant": spec["significant"],
               "Bonferroni pairs significant": "; ".join("-".join(sorted(p)) for p in spec["bonferroni_pairs"]) or "none"}
        for q in got["class"]:
            rows.append({"measure": name, "quantity": q, "paper": pap[q], "synthetic": got["synthetic"][q],
                         "class": got["class"][q]})
    return pd.DataFrame(rows, columns=["measure", "quantity", "paper", "synthetic", "class"])


def figures(df: pd.DataFrame, paper: dict | None = None) -> dict:
    """``{"fig12": Figure, "ratings": Figure}``. Fig. 12 has the panels of ``hrc.figures.study.fig12``
    (the figure of ``hrc study``, in its order) for the paper's measures the class has (velocity,
    assembly time and the questionnaires filled), its bars labelled "class" (the class's means, beside
    the paper's hollow diamonds). ``ratings`` shows the package's four ratings in the same style (the
    analysable ones; None when there is none). Each figure's legend goes where matplotlib finds the
    least overlap with the bars of its first panel."""
    from .. import stats
    from ..figures import study as fstudy

    _check_df(df)
    paper = stats.load_paper() if paper is None else paper
    measures = class_measures(df)
    names = _paper_measures(measures)
    fig = None
    if names:
        titles = {**dict(fstudy.PANELS), "velocity": VELOCITY_TITLE}
        fig = fstudy.condition_panels(df, [(stats.MEASURES[n], titles[n], n) for n, _ in fstudy.PANELS if n in names],
                                      paper, label="class")
    rated = [(r.column, f"rating: {r.name} (1-7, package's own)", None) for r in RATINGS.values()
             if r.column in measures.values()]
    ratings = fstudy.condition_panels(df, rated, None, label="class") if rated else None
    for f in (fig, ratings):
        if f is not None:
            f.axes[0].legend(fontsize=8, loc="best")
    return {"fig12": fig, "ratings": ratings}


VELOCITY_TITLE = "robot average velocity v_avg\n(normalised, no unit: 1 = full speed)"
"""The title of Fig. 12's velocity panel. v_avg has no unit: the control input v is normalised by its
maximum, v_bar_R = 1 (Section IV-A, eq. (13)), the robot's highest speed."""

ANOVA_SHOWN = ("name", "n", "F", "df1_applied", "df2_applied", "p", "correction", "eta2p", "mauchly_p",
               "gg_epsilon", "significant")


def analyze(df: pd.DataFrame, out_dir, alpha: float = 0.05) -> dict:
    """The chapter-10 pipeline on a class's rows: :func:`check_class_table`, then for every measure of
    :func:`class_measures` the repeated-measures ANOVA with Mauchly's test, the Greenhouse-Geisser
    correction where it applies and partial eta squared (``hrc.stats.anova_table``), Bonferroni paired
    t-tests (``hrc.stats.posthoc``); the class beside the paper (``hrc.stats.reproduction_table`` on the
    paper's measures the class has) and beside the synthetic study (:func:`beside`); Fig. 12 and the
    ratings figure (:func:`figures`). In ``"paper"`` (the reproduction table) the class's column is
    called ``class``, as in ``"synthetic"``. Writes ``anova.csv``, ``posthoc.csv``, ``fig12.png``,
    ``ratings.png`` and ``report.md`` into ``out_dir`` (created; all files appear together or none) and
    returns the tables: ``{"table", "anova", "posthoc", "paper", "synthetic"}``."""
    import matplotlib.pyplot as plt

    from .. import stats
    from .._cli import atomic_dir

    alpha = _checks.probability(alpha, "alpha")
    if isinstance(out_dir, str) and not out_dir.strip():
        raise ValueError("out_dir = '' is invalid: must name a folder")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ValueError(f"out_dir = {str(out)!r} is invalid: it exists and is not a folder")
    df = check_class_table(df)
    skipped: dict = {}
    measures = class_measures(df, skipped)
    if not measures:
        raise ValueError("nothing to analyse: no measure varies within players (" + "; ".join(skipped.values()) + ")")
    anova = stats.anova_table(df, measures, alpha=alpha)
    with warnings.catch_warnings():      # a pair equal for every player: T and p undefined, reported as '-'
        warnings.filterwarnings("ignore", "x and y are equals", UserWarning)
        warnings.filterwarnings("ignore", category=RuntimeWarning)
        post = pd.concat([posthoc(df, c, alpha=alpha).assign(name=n) for n, c in measures.items()],
                         ignore_index=True)
        figs = figures(df, stats.load_paper())
    post = post[["name", *[c for c in post.columns if c != "name"]]]
    paper = stats.load_paper()
    names = _paper_measures(measures)
    sub = {**paper, "measures": {n: paper["measures"][n] for n in names}}
    repro = stats.reproduction_table(df, sub, alpha=alpha).rename(columns={"package": "class"})
    synth = beside(df, paper=paper)
    report = _report(df, measures, skipped, anova, post, repro, synth, alpha)
    try:
        with atomic_dir(out) as stage:
            anova.to_csv(stage / "anova.csv", index=False)
            post.to_csv(stage / "posthoc.csv", index=False)
            if figs["fig12"] is not None:
                figs["fig12"].savefig(stage / "fig12.png", dpi=120, bbox_inches="tight")
            if figs["ratings"] is not None:
                figs["ratings"].savefig(stage / "ratings.png", dpi=120, bbox_inches="tight")
            (stage / "report.md").write_text(report)
    finally:
        for f in figs.values():
            if f is not None:
                plt.close(f)
    return {"table": df, "anova": anova, "posthoc": post, "paper": repro, "synthetic": synth, "report": report}


def _report(df, measures, skipped, anova, post, repro, synth, alpha) -> str:
    from .. import stats

    n = df["player"].nunique()
    unfinished = df.loc[~df["finished"].astype(bool)]
    partly = partly_filled(df)
    missing = [c for c in INSTRUMENTS if _INSTRUMENT_NAMES[c] not in measures and c not in partly]
    lines = [f"# A class's study: {n} players x {len(CONDITIONS)} conditions\n",
             f"Players: {', '.join(sorted(df['player'].unique()))}. Significance level {alpha:g}.",
             "Each measure: one-way repeated-measures ANOVA over C1..C4; Mauchly's test of sphericity; the "
             "Greenhouse-Geisser correction when sphericity is violated (or untestable, with fewer players than "
             "conditions); partial eta squared; Bonferroni-adjusted paired t-tests (hrc.stats).\n"]
    if len(unfinished):
        lines.append(f"Unfinished trials (their assembly time is the time at which the trial stopped): "
                     f"{_where(df, ~df['finished'].astype(bool))}.\n")
    if missing:
        lines.append("Not analysed, nobody filled them: " + ", ".join(INSTRUMENTS[c].name for c in missing) + ".\n")
    for c, who in partly.items():
        lines.append(f"Not analysed: {INSTRUMENTS[c].name} ({c}), filled for some rows and not others: missing for "
                     f"{who} (fill them in later with hrc.play.classroom.complete_row(row_file, {{'{c}': score}}) and "
                     "analyse again).\n")
    for name, why in skipped.items():
        lines.append(f"Not analysed: {name} ({why}).\n")
    lines += ["## Repeated-measures ANOVA\n", stats.to_markdown(anova[list(ANOVA_SHOWN)]),
              "## Bonferroni post hoc\n", stats.to_markdown(post)]
    if post["p_bonf"].isna().any():
        lines.append("A '-' p: the two conditions differ by the same amount for every player (zero variance of "
                     "the differences, e.g. the same score), so the paired t-test is undefined (counted as not "
                     "significant).\n")
    lines += [
              "## Beside the paper\n",
              f"The paper had 20 participants; this class has {n}. With few players a test that the paper found "
              "significant may well not be here: a different decision is not a failure to reproduce.\n",
              stats.to_markdown(repro),
              "## Beside the synthetic study (hrc/assets/study_default.csv) and the paper\n", stats.to_markdown(synth),
              "The ratings (rating_*) are the package's own questions and have no counterpart in the paper.\n"]
    return "\n".join(lines)


# --------------------------------------------------------------------------- command line
def _alpha(text: str) -> float:
    """argparse type of ``--alpha``: a number strictly between 0 and 1 (the message names the option)."""
    try:
        return _checks.probability(float(text), "--alpha")
    except ValueError:
        raise argparse.ArgumentTypeError(f"--alpha must be a number strictly between 0 and 1, got {text!r}") from None


def add_parser(subparsers):
    """Add ``analyze`` to the ``hrc`` command line (``subparsers`` from ``add_subparsers``)."""
    from .._cli import HelpFormatter, example, out_dir

    if not isinstance(subparsers, argparse._SubParsersAction):
        raise ValueError(f"subparsers = {subparsers!r:.80} is invalid: must be what ArgumentParser.add_subparsers() "
                         f"returns, not {_checks.kind(subparsers)}")
    help = ("analyse a class's own rows written by hrc play: repeated-measures ANOVA with Mauchly's test, the "
            "Greenhouse-Geisser correction and partial eta squared, Bonferroni post hoc, Fig. 12, the class beside "
            "the paper and the synthetic study")
    a = subparsers.add_parser("analyze", help=help, description=textwrap.fill(help[0].upper() + help[1:] + ".", 78),
                              epilog=example("python -m hrc analyze out/class --out out/class-analysis"),
                              formatter_class=HelpFormatter)
    a.add_argument("files", nargs="+", type=Path, metavar="FILES",
                   help="row files (<player>_<condition>.csv) and/or folders of them; every player needs all four "
                        "conditions, at least 2 players")
    a.add_argument("--out", type=out_dir, default=Path("out/analyze"), metavar="DIR",
                   help="folder for anova.csv, posthoc.csv, fig12.png, ratings.png, report.md (created)")
    a.add_argument("--alpha", type=_alpha, default=0.05, metavar="A",
                   help="significance level of every test: number strictly between 0 and 1, no unit")
    a.set_defaults(func=cmd_analyze)
    return a


def _check_out_apart(files, out) -> None:
    """Refuse an --out where rows are read (an input folder, or the folder of an input file): the
    tables written there would be read as rows by every later analysis of it."""
    where = Path(out).resolve()
    for f in files:
        f = Path(f)
        folder = f if f.is_dir() else f.parent
        if folder.resolve() == where:
            raise ValueError(f"--out {out} is invalid: the rows are read from {folder}; write the analysis "
                             "elsewhere (e.g. --out " + str(Path(out) / "analysis") + ")")


def cmd_analyze(args) -> int:
    """``hrc analyze``: read the rows, analyse, print the ANOVA table; 2 and one line on bad input."""
    import sys

    from .. import stats

    if not isinstance(args, argparse.Namespace) or not all(hasattr(args, k) for k in ("files", "out", "alpha")):
        raise ValueError(f"args = {args!r:.80} is invalid: must be the argparse.Namespace of `hrc analyze` "
                         "(with files, out and alpha)")
    try:
        _check_out_apart(args.files, args.out)
        res = analyze(read_rows(args.files), args.out, alpha=args.alpha)
    except (ValueError, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(stats.to_markdown(res["anova"][list(ANOVA_SHOWN)]))
    print(f"{res['table']['player'].nunique()} players; anova.csv, posthoc.csv, fig12.png, ratings.png, report.md "
          f"written to {args.out}")
    return 0
