"""Command line of hrc: ``python -m hrc trial | study | calibrate | figures`` (``--help`` on each).

Outputs are written atomically: every file goes to a temporary folder beside ``--out`` first and
is moved into place only when all of them are complete, so a failed run leaves no half-written file.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import shutil
import sys
import tempfile
import textwrap
from pathlib import Path

CONDITIONS = ("C1", "C2", "C3", "C4")


def _int_at_least(name: str, lo: int = 0, why: str = ""):
    """An argparse type: an integer >= ``lo`` (the message names the option and says why)."""
    def parse(text: str) -> int:
        try:
            val = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be an integer, got {text!r}") from None
        if val < lo:
            raise argparse.ArgumentTypeError(f"{name} must be >= {lo}{why}, got {val}")
        return val
    return parse


def _check_out(out: Path) -> None:
    """Fail before any work when ``--out`` cannot become a folder."""
    for p in (out, *out.parents):
        if p.exists():
            if not p.is_dir():
                raise ValueError(f"--out {out} is invalid: {p} exists and is not a folder")
            return


@contextlib.contextmanager
def atomic_dir(out: Path):
    """Yield a staging folder; on success move its files into ``out`` (created), else discard it."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        yield stage
        out.mkdir(parents=True, exist_ok=True)
        for f in sorted(stage.iterdir()):
            os.replace(f, out / f.name)
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def _json(obj, path: Path) -> None:
    path.write_text(json.dumps(obj, indent=2, sort_keys=True, default=_jsonable) + "\n")


def _jsonable(x):
    import numpy as np

    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, tuple):
        return list(x)
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")


def cmd_trial(args) -> int:
    from hrc import human, trial
    from hrc.params import DEFAULT

    if args.participant >= args.population:
        raise ValueError(f"--participant {args.participant} is invalid: the population has --population "
                         f"{args.population} participants (0 .. {args.population - 1})")
    people = human.population(args.population, seed=args.population_seed)
    result = trial.run_trial(people[args.participant], args.condition, seed=args.seed, params=DEFAULT)
    with atomic_dir(args.out) as stage:
        result.log.to_csv(stage / "log.csv", index=False)
        _json(result.measures, stage / "measures.json")
        _json(DEFAULT.to_dict(), stage / "params.json")
    print(json.dumps(result.measures, indent=2, default=_jsonable))
    return 0


def cmd_study(args) -> int:
    from hrc import stats, study
    from hrc.figures import study as fstudy

    df = study.run_study(n_participants=args.participants, seed=args.seed, workers=args.workers)
    paper = stats.load_paper_results()
    anova = stats.anova_table(df)
    table = stats.reproduction_table(df, paper)
    rates = (study.agreement_rates(df, study.load_model(), paper=paper)
             .pivot(index="decision", columns="measure", values="agree_share").reset_index())
    board = stats.scoreboard(table)
    head = (f"# Paper and package\n\nEmergent decisions (not targeted by any calibration): "
            f"{board.loc['emergent', 'agree']} of {board.loc['emergent', 'decisions']} as in the paper. "
            f"Decisions the response model's calibration targets (questionnaire omnibus and sphericity): "
            f"{board.loc['calibrated', 'agree']} of {board.loc['calibrated', 'decisions']}.\n\n")
    report = (head + stats.to_markdown(table) + "\n## How robust is each questionnaire decision?\n\n"
              "Share of 200 fresh draws of the answers (same trials) whose decision agrees with the paper "
              "(`hrc.study.agreement_rates`).\n\n" + stats.to_markdown(rates))
    with atomic_dir(args.out) as stage:
        wall_clock = [c for c in ("wall_time_s", "mpc_solve_ms_median") if c in df.columns]
        df.drop(columns=wall_clock).to_csv(stage / "study.csv", index=False)  # byte-reproducible
        anova.to_csv(stage / "anova.csv", index=False)
        (stage / "reproduction.md").write_text(report + "\n")
        fig = fstudy.fig12(df)
        fig.savefig(stage / "fig12.png", dpi=120, bbox_inches="tight")
    print(report)
    return 0


def cmd_calibrate(args) -> int:
    """Refit the questionnaire response model (and the shipped default study table)."""
    from hrc import study

    argv = ["calibrate", "--participants", str(args.participants), "--seed", str(args.seed),
            "--workers", str(args.workers)]
    if args.model is not None:
        argv += ["--out", str(args.model)]
    if args.save_study is not None:
        argv += ["--save-study", str(args.save_study)]
    if args.save_fixed is not None:
        argv += ["--save-fixed", str(args.save_fixed)]
    return study.main(argv)


def cmd_figures(args) -> int:
    import matplotlib

    matplotlib.use("Agg")
    from hrc.figures import overview

    with atomic_dir(args.out) as stage:
        ax = overview.control_framework()
        ax.figure.savefig(stage / "fig8_control_framework.png", dpi=120, bbox_inches="tight")
    print(f"figures written to {args.out}")
    return 0


class HelpFormatter(argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter):
    """Descriptions and epilogs as written (line breaks kept); each option's default appended to its
    help, except for required options and for those whose None default the help text explains."""

    def _get_help_string(self, action):
        if action.required or action.default is None:
            return action.help
        return super()._get_help_string(action)


def _example(line: str) -> str:
    return f"Example:\n  {line}"


SEED_HELP = "integer >= 0, no unit"


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m hrc", formatter_class=HelpFormatter,
        description="Command line of hrc: run one trial, the synthetic study, the response-model calibration,\n"
                    "or draw the figures. Each subcommand has its own --help.\n\n"
                    "Outputs are written atomically: a failed run leaves no half-written file in --out.",
        epilog=_example("python -m hrc trial --participant 3 --condition C4 --seed 0 --out out/trial"))
    sub = p.add_subparsers(dest="command", required=True)

    def add(name, help, example):
        return sub.add_parser(name, help=help, description=textwrap.fill(help[0].upper() + help[1:] + ".", 78),
                              epilog=_example(example), formatter_class=HelpFormatter)

    t = add("trial", "run one closed-loop trial of one participant under one condition",
            "python -m hrc trial --participant 3 --condition C4 --seed 0 --out out/trial")
    t.add_argument("--participant", type=_int_at_least("--participant"), required=True, metavar="I",
                   help="index of the synthetic participant in the seeded population: integer 0 .. N-1 "
                        "with N = --population; required")
    t.add_argument("--condition", choices=CONDITIONS, required=True,
                   help="experimental condition: C1 manual speed wheel, C2 pHRI MPC, C3 trust MPC, "
                        "C4 trust MPC with the faces shown; required")
    t.add_argument("--seed", type=_int_at_least("--seed"), default=0, metavar="S",
                   help=f"seed of the trial's random streams (hand, motion capture, wheel, physics): {SEED_HELP}")
    t.add_argument("--population", type=_int_at_least("--population", 1), default=20, metavar="N",
                   help="size of the seeded population, in participants: integer >= 1; the study has 20")
    t.add_argument("--population-seed", type=_int_at_least("--population-seed"), default=0, metavar="S",
                   help=f"seed that draws the population's participants: {SEED_HELP}")
    t.add_argument("--out", type=Path, required=True, metavar="DIR",
                   help="folder for log.csv, measures.json, params.json (created); required")
    t.set_defaults(func=cmd_trial)

    s = add("study", "run the synthetic within-subject study and its statistics",
            "python -m hrc study --out out/study --participants 20 --seed 0 --workers 2")
    s.add_argument("--out", type=Path, required=True, metavar="DIR",
                   help="folder for study.csv, anova.csv, reproduction.md, fig12.png (created); required")
    s.add_argument("--participants", type=_int_at_least("--participants", 2, " (an RM-ANOVA needs two)"), default=20,
                   metavar="N", help="number of synthetic participants, each in all four conditions: "
                                     "integer >= 2 (an RM-ANOVA needs two)")
    s.add_argument("--seed", type=_int_at_least("--seed"), default=0, metavar="S",
                   help=f"seed of the whole study (population, training, trials, answers): {SEED_HELP}")
    s.add_argument("--workers", type=_int_at_least("--workers", 1), default=2, metavar="W",
                   help="parallel worker processes for the trials: integer >= 1 (1: all in this process); "
                        "the results do not depend on it")
    s.set_defaults(func=cmd_study)

    k = add("calibrate", "run the study's physics and refit the questionnaire response model to the paper "
            "(writes assets/response_model.json unless --model says otherwise)",
            "python -m hrc calibrate --save-study assets/study_default.csv --save-fixed assets/study_fixed_order.csv")
    k.add_argument("--participants", type=_int_at_least("--participants", 2, " (an RM-ANOVA needs two)"), default=20,
                   metavar="N", help="number of synthetic participants to fit on: integer >= 2 "
                                     "(an RM-ANOVA needs two)")
    k.add_argument("--seed", type=_int_at_least("--seed"), default=0, metavar="S",
                   help=f"seed of the study that is fitted: {SEED_HELP}")
    k.add_argument("--workers", type=_int_at_least("--workers", 1), default=2, metavar="W",
                   help="parallel worker processes for the trials: integer >= 1 (1: all in this process)")
    k.add_argument("--model", type=Path, default=None, metavar="FILE",
                   help="JSON file for the fitted model, in an existing folder "
                        "(default: the shipped assets/response_model.json)")
    k.add_argument("--save-study", type=Path, default=None, metavar="FILE",
                   help="also write the study's trial table as CSV, in an existing folder; "
                        "assets/study_default.csv is the shipped one (default: not written)")
    k.add_argument("--save-fixed", type=Path, default=None, metavar="FILE",
                   help="also run the same participants in the fixed order C1, C2, C3, C4 (no counterbalancing) "
                        "and write that table as CSV; assets/study_fixed_order.csv is the shipped one "
                        "(default: not run)")
    k.set_defaults(func=cmd_calibrate)

    f = add("figures", "write the control-framework diagram (Fig. 8) as PNG",
            "python -m hrc figures --out out/figures")
    f.add_argument("--out", type=Path, default=Path("out/figures"), metavar="DIR",
                   help="folder for fig8_control_framework.png (created)")
    f.set_defaults(func=cmd_figures)
    return p


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    try:
        if getattr(args, "out", None) is not None:
            _check_out(Path(args.out))
        return args.func(args)
    except (ValueError, OSError) as err:  # bad input or an unwritable path: one clear line, no traceback
        print(f"error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
