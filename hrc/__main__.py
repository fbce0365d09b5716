"""The one command line of hrc: ``python -m hrc trial | study | calibrate | figures | fit-vref | power |
play | analyze`` (``--help`` on each); installed as the ``hrc`` console script too. ``play`` and
``analyze`` (be the worker, and analyse a class's rows) are declared in :mod:`hrc.play.server` and
:mod:`hrc.play.analysis`.

Outputs are written atomically: every file goes to a temporary folder beside ``--out`` first and
is moved into place only when all of them are complete, so a failed run leaves no half-written file.
A trial's folder is its record: ``params.json`` (``hrc.params.Params.to_json``) and ``run.json``
(participant, population, condition, seeds, the command that re-runs it) are all that
``hrc trial --params`` needs to write the same ``log.csv`` again, byte for byte.
Every command that runs trials (``trial``, ``study``, ``calibrate``, ``power``, ``play``) takes
``--params FILE`` and ``--mpc-solver NAME`` (the solver of eqs. (15) and (23), one of
``hrc.params.MPC_SOLVERS``): :func:`hrc._cli.add_settings`, read by :func:`hrc._cli.settings`.

``hrc study`` and ``hrc power`` keep every finished trial in ``--out/trials`` as it completes
(``hrc.study.resume``): Ctrl-C prints one line (``interrupted: K of N trials kept in DIR; rerun to resume``)
and exits with 130; the same command then runs only the missing trials and writes the same files,
byte for byte; a rerun with other arguments into the same --out is refused.

Signals: SIGTERM is handled like Ctrl-C (SIGINT) by every subcommand (:func:`interruptible`): the
running command unwinds (a pool's workers are ended, a staging folder or temporary file is removed,
finished trials stay kept), one line says what happened, and the exit code is 128 + the signal
(130 for SIGINT, 143 for SIGTERM). Work is bounded at the door: every count option has an upper
bound (:data:`LIMITS`), ``--max-time`` at most :data:`MAX_TRIAL_TIME`, and the connection to a
``--scheduler`` a deadline (:data:`SCHEDULER_TIMEOUT_S`).
"""
from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import os
import shutil
import sys
import tempfile
import textwrap
from pathlib import Path

from . import conditions
from ._cli import (  # noqa: F401 (LIMITS, atomic_dir, interruptible, ...: hrc.__main__'s names before issue 32)
    LIMITS,
    HelpFormatter,
    add_settings,
    atomic_dir,
    example,
    int_at_least,
    interrupt_code,
    interruptible,
    out_dir,
    positive,
    scheduler_address,
    seconds,
    settings,
    signal_note,
)
from .conditions import CONDITIONS  # noqa: F401  (hrc.__main__.CONDITIONS: the study's four, as everywhere)

MAX_TRIAL_TIME = 3600.0
"""The longest ``--max-time`` (simulated s): an hour, 30 times the longest trial of the default study."""
SCHEDULER_TIMEOUT_S = 30.0
"""Deadline (s) for a ``--scheduler`` to answer (connection and handshake), and again for a worker to join."""
def _check_file(path: Path, option: str, out: Path | None = None) -> None:
    """Fail before any work unless ``path`` can become a file: in an existing folder (or in ``out``,
    the command's --out folder, which is created)."""
    path = Path(path)
    in_out = out is not None and path.parent.resolve() == Path(out).resolve()
    if path.is_dir() or not (path.parent.is_dir() or in_out):
        raise ValueError(f"{option} {path} is invalid: must be a file in an existing folder"
                         + (" or in --out" if out is not None else ""))


def _versions() -> dict:
    """Versions of hrc and of the packages the numbers of a trial depend on (for run.json)."""
    from importlib import metadata

    out = {"python": sys.version.split()[0]}
    for name in ("hrc", "numpy", "scipy", "mujoco", "dm-control", "placo", "cvxpy", "clarabel", "osqp", "filterpy"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def _check_out(out: Path) -> None:
    """Fail before any work when ``--out`` cannot become a folder: a file in the way, or the
    nearest existing folder above it not writable (tried by making and removing a probe folder)."""
    for p in (out, *out.parents):
        if p.exists():
            if not p.is_dir():
                raise ValueError(f"--out {out} is invalid: {p} exists and is not a folder")
            try:
                shutil.rmtree(tempfile.mkdtemp(prefix=".hrc-probe.", dir=p))
            except OSError as err:
                raise ValueError(f"--out {out} is invalid: cannot write in {p} "
                                 f"({err.strerror or type(err).__name__})") from None
            return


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


def _trial_params(args):
    """``hrc trial``'s checks before any work, and the trial's parameters (``--params`` or the defaults)."""
    from hrc import human

    if args.participant >= args.population:
        raise ValueError(f"--participant {args.participant} is invalid: the population has --population "
                         f"{args.population} participants (0 .. {args.population - 1})")
    if args.population > human.MAX_POPULATION:
        raise ValueError(f"--population {args.population} is invalid: must be <= {human.MAX_POPULATION}")
    params = settings(args)
    _check_max_time(args.max_time, params)
    if args.html is not None:
        _check_file(args.html, "--html", args.out)
        if Path(args.html).parent.is_dir() and not os.access(Path(args.html).parent, os.W_OK | os.X_OK):
            raise ValueError(f"--html {args.html} is invalid: cannot write in {Path(args.html).parent}")
        if Path(args.html).parent.resolve() == Path(args.out).resolve() and Path(args.html).name in TRIAL_FILES:
            raise ValueError(f"--html {args.html} is invalid: {Path(args.html).name} is one of the trial's own files")
    return params


def _trial_record(args, log_csv: str, setup: dict) -> dict:
    """``run.json`` of a trial: its arguments, the study's set-up of it (``hrc.study.design.trial_setup``), the
    command that re-runs it, the log's hash, the versions."""
    import hashlib
    import shlex

    rerun = ["python", "-m", "hrc", "trial", "--participant", str(args.participant), "--condition", args.condition,
             "--seed", str(args.seed), "--population", str(args.population),
             "--max-time", repr(args.max_time),
             "--params", str(Path(args.out) / "params.json"),
             "--out", os.path.normpath(str(args.out)) + "-rerun"]
    return {"what": "one closed-loop trial of hrc (python -m hrc trial); params.json holds every parameter; "
                    "rerun (from the folder the trial was run in) writes the same log.csv, byte for byte",
            "participant": args.participant, "population": args.population,
            "population_seed": args.seed, "condition": args.condition, "seed": args.seed,
            "max_time_s": args.max_time, "params": "params.json",
            "mpc_solver": setup["params"].mpc.solver, "mpc_backend": setup["params"].mpc.backend,
            "study_trial": {"trial_seed": setup["seed"], "position": setup["position"],
                            "products_before": setup["products_before"], "trust_coeffs": list(setup["trust_coeffs"]),
                            "T_min": setup["params"].mpc.T_min, "training": setup["training"]},
            "rerun": shlex.join(rerun), "log_csv_sha256": hashlib.sha256(log_csv.encode()).hexdigest(),
            "versions": _versions()}


def cmd_trial(args) -> int:
    """The study's trial of --participant in --condition: row (participant, condition) of
    ``run_study(--population, seed=--seed)``, set up by ``hrc.study.design.trial_setup`` (the participant's
    training block in the cell, their identified a, b, c and T_min, the trial seed, the practice)."""
    import functools

    from hrc.study import design as study
    from hrc.trial import loop as trial

    params = _trial_params(args)
    if args.population_seed is not None and args.population_seed != args.seed:
        raise ValueError(f"--population-seed {args.population_seed} is invalid: the study draws its participants "
                         f"with its own seed, --seed {args.seed} (leave --population-seed out)")
    if args.population < 2:
        raise ValueError(f"--population {args.population} is invalid: the study has at least 2 participants")
    run_trial = functools.partial(trial.run_trial, max_time=args.max_time)
    setup = study.trial_setup(args.participant, args.condition, args.population, args.seed, params, trial_fn=run_trial)
    result = run_trial(setup["participant"], args.condition, seed=setup["seed"], params=setup["params"],
                       trust_coeffs=setup["trust_coeffs"], products_before=setup["products_before"])
    log_csv = result.log.to_csv(index=False)
    run = _trial_record(args, log_csv, setup)
    html = None if args.html is None else Path(args.html)
    into_out = html is not None and html.parent.resolve() == Path(args.out).resolve()
    if html is not None:
        from hrc.scene import cell_scene as scene
    with contextlib.ExitStack() as cleanup:
        html_tmp = None
        if html is not None and not into_out:   # the replay first: a failed export leaves nothing written
            fd, name = tempfile.mkstemp(prefix=f".{html.name}.", suffix=".tmp", dir=html.parent)
            os.close(fd)
            html_tmp = Path(name)
            cleanup.callback(html_tmp.unlink, missing_ok=True)
            scene.export_trial_html(result.log, html_tmp, params=params)
        with atomic_dir(args.out) as stage:
            (stage / "log.csv").write_bytes(log_csv.encode("utf-8"))   # what DataFrame.to_csv(path) writes
            _json(result.measures, stage / "measures.json")
            (stage / "params.json").write_text(params.to_json())
            _json(run, stage / "run.json")
            if into_out:                        # the page goes into --out with the rest
                scene.export_trial_html(result.log, stage / html.name, params=params)
        if html_tmp is not None:
            os.replace(html_tmp, html)
    print(json.dumps(result.measures, indent=2, default=_jsonable))
    if args.html is not None:
        print(f"3D replay written to {args.html}", file=sys.stderr)
    return 0


TRIAL_FILES = ("log.csv", "measures.json", "params.json", "run.json")
"""What ``hrc trial`` writes into --out."""


def cmd_study(args) -> int:
    import functools

    from hrc.study import design as study
    from hrc.study import resume
    from hrc.trial import loop as trial

    params = settings(args)
    _check_max_time(args.max_time, params)
    keep = Path(args.out) / KEPT_TRIALS
    try:
        try:
            df = study.run_study(n_participants=args.participants, seed=args.seed, workers=args.workers, params=params,
                                 trial_fn=functools.partial(trial.run_trial, max_time=args.max_time), keep=keep,
                                 progress=sys.stderr.isatty())
        except resume.ManifestMismatch as err:
            raise ValueError(_mismatch(err, args.out, STUDY_OPTIONS)) from None
        anova, report = _study_report(df, args.max_time)
        with atomic_dir(args.out) as stage:
            wall_clock = [c for c in ("wall_time_s", "mpc_solve_ms_median") if c in df.columns]
            df.drop(columns=wall_clock).to_csv(stage / "study.csv", index=False)  # byte-reproducible
            anova.to_csv(stage / "anova.csv", index=False)
            (stage / "reproduction.md").write_text(report + "\n")
            fig = _study_figure(df)
            if fig is not None:
                fig.savefig(stage / "fig12.png", dpi=120, bbox_inches="tight")
    except KeyboardInterrupt:
        return _interrupted(keep, 4 * args.participants, args.out)
    shutil.rmtree(keep, ignore_errors=True)     # every trial is in study.csv now
    print(report)
    return 0


def _study_report(df, max_time: float | None = None) -> tuple:
    """The ANOVA table and reproduction.md of a study table (the honest scoreboard of
    ``hrc.study.power.reproduction_report``, paper beside package, robustness). When a measure's F test is
    undefined (no error variance: with a short --max-time every trial is cut before it finishes, so
    every assembly time is --max-time), the run is a quick check: the report says so, names the
    measures left out and why, and holds the ANOVA of the others (or none)."""
    from hrc import stats
    from hrc.study import power

    defined, skipped = _defined_measures(df)
    if skipped:
        return _quick_report(df, defined, skipped, max_time)
    return stats.anova_table(df), power.reproduction_report(df)


def _defined_measures(df) -> tuple[dict, dict]:
    """The paper's measures whose F test is defined on ``df`` (name -> column), and the others (name -> why)."""
    from hrc import stats

    defined, skipped = {}, {}
    for name, col in stats.MEASURES.items():
        try:
            stats.rm_anova(df, col)
            defined[name] = col
        except ValueError as err:
            skipped[name] = str(err)
    return defined, skipped


def _study_figure(df):
    """Fig. 12 of a study table; of a quick check, the same panels for the measures it can show (None: none)."""
    from hrc.figures import study as fstudy

    defined, skipped = _defined_measures(df)
    if not skipped:
        return fstudy.fig12(df)
    if not defined:
        return None
    titles = dict(fstudy.PANELS)
    return fstudy.condition_panels(df, [(col, titles.get(name, name), name) for name, col in defined.items()],
                                   None, label="quick check")


def _quick_report(df, defined: dict, skipped: dict, max_time) -> tuple:
    """reproduction.md and anova.csv of a quick check (see :func:`_study_report`)."""
    import pandas as pd

    from hrc import stats

    cut = int((~df["finished"].astype(bool)).sum()) if "finished" in df.columns else 0
    lines = ["# A quick check, not the study\n",
             f"{cut} of {len(df)} trials were cut at --max-time {max_time:g} s before they finished "
             "(the default study's trials take about 27-115 s), so this run checks that the pipeline runs; "
             "it is not set beside the paper. Not analysed (their F test is undefined):\n"]
    lines += [f"- {name}: {why}" for name, why in skipped.items()]
    anova = stats.anova_table(df, defined) if defined else pd.DataFrame(columns=["name", "F", "p", "significant"])
    if defined:
        lines += ["\n## Repeated-measures ANOVA of the others\n", stats.to_markdown(anova),
                  "\nfig12.png shows these measures only."]
    else:
        lines.append("\nNo measure can be analysed, so no fig12.png is written.")
    return anova, "\n".join(lines)


KEPT_TRIALS = "trials"
"""Folder under ``hrc study`` / ``hrc power``'s --out where finished trials are kept while it runs."""
STUDY_OPTIONS = {"n_participants": "--participants", "seed": "--seed", "trial_fn": "--max-time",
                 "params_sha256": "the parameters (--params, --mpc-solver)", "order": "the condition order"}
POWER_OPTIONS = {"ns": "--ns", "n_rep": "--reps", "seed": "--participants-seed", "trial_fn": "--max-time",
                 "params_sha256": "the parameters (--params, --mpc-solver)"}
"""The option behind each manifest entry of a kept run (hrc.study.resume), for the message that refuses a rerun."""


def _mismatch(err, out, options: dict) -> str:
    """The refusal of a rerun into an --out that holds another run's trials, naming the option."""
    what = options.get(err.key, err.key)
    return (f"--out {out} holds the kept trials of a run with other arguments: {what} was {err.kept!r} there "
            f"and is {err.now!r} now; rerun with the same arguments to resume, or use another --out "
            f"(or delete {Path(out) / KEPT_TRIALS} to start over)")


def _interrupted(keep: Path, total: int, out) -> int:
    """Ctrl-C or SIGTERM: one line saying what is kept, exit code 128 + the signal, no traceback."""
    from hrc.study import resume

    print(f"interrupted{signal_note()}: {resume.count_kept(keep)} of {total} trials kept in {out}; "
          "rerun to resume", file=sys.stderr)
    return interrupt_code()


def _check_max_time(max_time: float, params) -> None:
    if max_time < params.control.Ts_clik:
        raise ValueError(f"--max-time {max_time} is invalid: must be >= Ts_clik = {params.control.Ts_clik} s "
                         "(one control tick)")
    if max_time > MAX_TRIAL_TIME:
        raise ValueError(f"--max-time {max_time:g} is invalid: must be <= {MAX_TRIAL_TIME:g} s (MAX_TRIAL_TIME: "
                         "an hour of simulated time, 30 times the longest trial of the default study)")


def cmd_calibrate(args) -> int:
    """Refit the questionnaire response model (and the shipped default study table)."""
    from hrc.stats import load_paper
    from hrc.study import calibration, reproducibility, response
    from hrc.study import design as study

    targets = [Path(args.model) if args.model is not None else response.MODEL_PATH]
    targets += [Path(p) for p in (args.save_study, args.save_fixed) if p is not None]
    options = ["--model"] + [o for o, p in (("--save-study", args.save_study), ("--save-fixed", args.save_fixed))
                             if p is not None]
    for option, path in zip(options, targets):      # before minutes of physics, not after
        if path.is_dir() or not path.parent.is_dir():
            raise ValueError(f"{option} {path} is invalid: must be a file in an existing folder")
    params = settings(args)
    df = study.run_study(args.participants, args.seed, workers=args.workers, model=response.identity_model(),
                         progress=True, params=params)
    model = calibration.calibrate(df, load_paper())       # reads the trial measures only, not the scores
    model = dataclasses.replace(model, fitted_on={"n_participants": args.participants, "seed": args.seed})
    staged = []
    try:
        staged.append(response.save_model(model, targets[0].with_name(f".{targets[0].name}.tmp")))
        tables = []
        if args.save_study is not None:             # scored by the fitted model, as `hrc study` would
            tables.append(df)
        if args.save_fixed is not None:
            tables.append(study.run_study(args.participants, args.seed, workers=args.workers, model=model,
                                          progress=True, order="fixed", params=params))
        for table, path in zip(tables, targets[1:]):
            staged.append(path.with_name(f".{path.name}.tmp"))
            response.rescore(table, model, args.seed).to_csv(staged[-1], index=False)
        for tmp, path in zip(staged, targets):      # moved into place only once all are written
            os.replace(tmp, path)
            print(f"wrote {path}")
    finally:
        for tmp in staged:
            tmp.unlink(missing_ok=True)
    # what wrote these files: the checks across machines read it (hrc.study.reproducibility)
    roles = ["model"] + [r for r, p in (("study", args.save_study), ("fixed", args.save_fixed)) if p is not None]
    arguments = {"participants": args.participants, "seed": args.seed}
    arguments.update({k: v for k, v in (("params", None if args.params is None else str(args.params)),
                                         ("mpc_solver", args.mpc_solver)) if v is not None})
    print(f"wrote {reproducibility.write_provenance(targets[0], arguments, dict(zip(roles, targets)))}")
    return 0


def cmd_fit_vref(args) -> int:
    """Refit the reference working speed v_ref(S) from the synthetic experts and write its JSON."""
    from hrc import trust

    path = Path(args.v_ref) if args.v_ref is not None else trust.V_REF_PATH
    _check_file(path, "--v-ref")
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        info = trust.refit_v_ref_asset(tmp, seed=args.seed, n_products=args.products,
                                       n_harmonics=args.harmonics)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
        trust.load_v_ref.cache_clear()
    print(f"wrote {path}: {info['n_samples']} samples, rmse {info['rmse_in_progress']:.4f} "
          f"(floor {info['rmse_floor_binned']:.4f})")
    return 0


def cmd_figures(args) -> int:
    import matplotlib

    matplotlib.use("Agg")
    from hrc.figures import overview

    with atomic_dir(args.out) as stage:
        ax = overview.control_framework()
        ax.figure.savefig(stage / "fig8_control_framework.png", dpi=120, bbox_inches="tight")
    print(f"figures written to {args.out}")
    return 0


def _int_list(name: str, lo: int, why: str = ""):
    """An argparse type: comma-separated distinct integers >= ``lo``, e.g. 8,12,16."""
    def parse(text: str) -> list[int]:
        if len(text) > 1000:
            raise argparse.ArgumentTypeError(f"{name} must be at most 50 sizes, got {len(text)} characters")
        from hrc import _checks

        parts = [s.strip() for s in text.split(",")]
        try:
            vals = [int(s) for s in parts]
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be comma-separated integers, e.g. 8,12, got "
                                             f"{_checks.short(text, 60)}") from None
        if any(v < lo for v in vals):
            raise argparse.ArgumentTypeError(f"{name} must all be >= {lo}{why}, got {_checks.short(text, 60)}")
        if any(v > LIMITS[name] for v in vals) or len(vals) > 50:     # the input named by what breaks the rule
            got = f"{len(vals)} sizes" if len(vals) > 50 else f"{max(vals)}"
            raise argparse.ArgumentTypeError(f"{name} must be at most 50 sizes, each <= {LIMITS[name]} "
                                             f"(hrc.__main__.LIMITS), got {got}")
        if len(set(vals)) != len(vals):
            raise argparse.ArgumentTypeError(f"{name} must be distinct, got {_checks.short(text, 60)}")
        return vals
    return parse


POWER_FILES = ("power.csv", "trials.csv", "power.png")
"""What ``hrc power`` writes into --out."""


def _power_executor(stack: contextlib.ExitStack, scheduler: str | None, workers: int) -> tuple:
    """Where ``hrc power`` runs its trials, closed by ``stack``: (executor or None, where in words, worker
    threads): the dask cluster at ``scheduler``, this process (1 worker), a dask LocalCluster, or a
    process pool when dask.distributed is not installed."""
    import concurrent.futures as cf

    distributed = None
    if scheduler is not None or workers > 1:
        try:
            import distributed
        except ImportError:
            if scheduler is not None:
                raise ValueError("--scheduler needs dask.distributed (pip install distributed)") from None
    if scheduler is not None:
        _probe_scheduler(scheduler, SCHEDULER_TIMEOUT_S)     # a deadline: Client() alone can wait forever
        client = stack.enter_context(distributed.Client(scheduler, timeout=f"{SCHEDULER_TIMEOUT_S:g}s"))
        try:
            client.wait_for_workers(1, timeout=SCHEDULER_TIMEOUT_S)
        except (TimeoutError, OSError):
            raise ValueError(f"--scheduler {scheduler}: no worker joined within {SCHEDULER_TIMEOUT_S:g} s "
                             "(start dask workers with hrc installed)") from None
        threads = sum(client.nthreads().values())
        return client.get_executor(), f"the dask cluster at {scheduler} ({threads} worker threads)", threads
    if workers == 1:
        return None, "this process", 1
    if distributed is not None:
        cluster = stack.enter_context(distributed.LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None))
        return stack.enter_context(distributed.Client(cluster)).get_executor(), \
            f"a dask LocalCluster of {workers} workers", workers
    return stack.enter_context(cf.ProcessPoolExecutor(max_workers=workers)), f"{workers} local worker processes", workers


def _probe_scheduler(address: str, timeout: float) -> None:
    """ValueError unless a dask scheduler answers at ``address`` within ``timeout`` seconds: a TCP
    connection, the comm handshake and one ``identity`` call, all under one deadline (a server that
    accepts connections and never answers would otherwise hang ``distributed.Client``)."""
    import asyncio

    from distributed.comm import connect

    async def ask():
        comm = await connect(address, timeout=timeout)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    async def within():
        return await asyncio.wait_for(ask(), timeout)

    try:
        reply = asyncio.run(within())
    except TimeoutError:
        raise ValueError(f"--scheduler {address} is invalid: no dask scheduler answered within {timeout:g} s "
                         "(SCHEDULER_TIMEOUT_S)") from None
    except (OSError, ValueError, TypeError) as err:
        raise ValueError(f"--scheduler {address} is invalid: cannot reach a dask scheduler there "
                         f"({str(err)[:120]})") from None
    if not isinstance(reply, dict) or reply.get("type") != "Scheduler":
        raise ValueError(f"--scheduler {address} is invalid: what answered there is not a dask scheduler")


def cmd_power(args) -> int:
    """Power curve from new participants: every replicate a fresh population through the whole study."""
    import functools
    import time

    from hrc import _checks
    from hrc.study import power, resume
    from hrc.trial import loop as trial

    if args.scheduler is not None and args.workers is not None:
        raise ValueError("--workers is invalid with --scheduler: the cluster's own workers run the trials")
    params = settings(args)
    _check_max_time(args.max_time, params)
    workers = _checks.workers(2 if args.workers is None else args.workers, "--workers")   # clamped to the cores
    trial_fn = functools.partial(trial.run_trial, max_time=args.max_time)
    keep = Path(args.out) / KEPT_TRIALS
    try:
        with contextlib.ExitStack() as stack:
            executor, where, threads = _power_executor(stack, args.scheduler, workers)
            # enough replicates at once to keep two trials per worker thread queued (the smallest n has 4 n)
            in_flight = max(power.REPLICATES_IN_FLIGHT, -(-2 * threads // (4 * min(args.ns))))
            t0 = time.perf_counter()
            try:
                pc, trials = power.power_curve(None, ns=args.ns, n_rep=args.reps, seed=args.participants_seed,
                                               executor=executor, resimulate=True, trial_fn=trial_fn, params=params,
                                               progress=sys.stderr.isatty(), in_flight=in_flight,
                                               return_trials=True, keep=keep)
            except resume.ManifestMismatch as err:
                raise ValueError(_mismatch(err, args.out, POWER_OPTIONS)) from None
            wall = time.perf_counter() - t0
        _write_power(args.out, pc, trials, args.reps)
    except KeyboardInterrupt:
        return _interrupted(keep, power.n_trials(args.ns, args.reps), args.out)
    shutil.rmtree(keep, ignore_errors=True)     # every trial is in trials.csv now
    print(pc.to_string(index=False))
    print(f"{len(trials)} trials ({len(pc) * args.reps} replicates) in {wall:.0f} s on {where}; "
          f"written to {args.out}", file=sys.stderr)
    return 0


def _write_power(out, pc, trials, reps: int) -> None:
    """power.csv, trials.csv (without the wall-clock columns, so byte-reproducible) and power.png."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hrc.figures import study as fstudy

    with atomic_dir(out) as stage:
        pc.to_csv(stage / "power.csv", index=False)
        timing = [c for c in ("wall_time_s", "mpc_solve_ms_median") if c in trials.columns]
        trials.drop(columns=timing).to_csv(stage / "trials.csv", index=False)   # byte-reproducible
        ax = fstudy.power_plot(pc)
        ax.set_title(f"fresh populations, physics re-run: {reps} replicates per n", fontsize=10)
        ax.figure.savefig(stage / "power.png", dpi=120, bbox_inches="tight")
        plt.close(ax.figure)


SEED_HELP = "integer >= 0, no unit"


def _add(sub, name: str, help: str, line: str) -> argparse.ArgumentParser:
    """A subcommand with its help as description and one example command line as epilog."""
    return sub.add_parser(name, help=help, description=textwrap.fill(help[0].upper() + help[1:] + ".", 78),
                          epilog=example(line), formatter_class=HelpFormatter)


def _trial_parser(sub) -> None:
    """The ``trial`` subcommand and its options."""
    t = _add(sub, "trial", "run the study's closed-loop trial of one participant under one condition "
             "(their training block first: identified a, b, c and T_min; the study's trial seed and practice)",
             "python -m hrc trial --participant 3 --condition C4 --seed 0 --out out/trial")
    t.add_argument("--participant", type=int_at_least("--participant"), required=True, metavar="I",
                   help="index of the synthetic participant in the seeded population: integer 0 .. N-1 "
                        "with N = --population; required")
    t.add_argument("--condition", choices=conditions.runnable(), required=True,
                   help="condition, one of hrc.conditions.RUNNABLE: the study's C1 manual speed wheel, C2 pHRI MPC, "
                        "C3 trust MPC, C4 trust MPC with the faces shown, and any other registered there (run after "
                        "the participant's four study trials, with a seed of its own); required")
    t.add_argument("--seed", type=int_at_least("--seed"), default=0, metavar="S",
                   help="seed of the study (hrc study --seed): it draws the population, the participant's "
                        f"training and the trial's random streams, so the trial is that study's row: {SEED_HELP}")
    t.add_argument("--population", type=int_at_least("--population", 1), default=20, metavar="N",
                   help="size of the seeded population, in participants: integer 1 .. 1000000 "
                        "(hrc.human.MAX_POPULATION); the study has 20; only --participant is drawn")
    t.add_argument("--population-seed", type=int_at_least("--population-seed"), default=None, metavar="S",
                   help=f"seed that draws the population's participants: must equal --seed, the study's: "
                        f"{SEED_HELP} (default: --seed)")
    t.add_argument("--max-time", type=seconds("--max-time"), default=600.0, metavar="SECONDS",
                   help="longest trial, in simulated seconds: number >= Ts_clik (0.01 s); a trial not done by "
                        "then stops there and its measures say finished: false")
    add_settings(t, "parameters as JSON, e.g. the params.json of an earlier trial (nested by group, "
                    "checked on load; a field left out keeps its default); with that trial's --participant, "
                    "--condition, seeds and --max-time (its run.json) the log.csv is the same, byte for byte "
                    "(default: the package's parameters, hrc.params.DEFAULT)")
    t.add_argument("--html", type=Path, default=None, metavar="FILE",
                   help="also write the trial's 3D replay (meshcat: the arm, the hand, the faces) as one "
                        "self-contained HTML page, about 3-4.5 MB, in an existing folder or in --out "
                        "(default: not written)")
    t.add_argument("--out", type=out_dir, required=True, metavar="DIR",
                   help="folder for log.csv, measures.json, params.json, run.json (created); required")
    t.set_defaults(func=cmd_trial)


def _study_parser(sub) -> None:
    """The ``study`` subcommand and its options."""
    s = _add(sub, "study", "run the synthetic within-subject study and its statistics",
             "python -m hrc study --out out/study --participants 20 --seed 0 --workers 2")
    s.add_argument("--out", type=out_dir, required=True, metavar="DIR",
                   help="folder for study.csv, anova.csv, reproduction.md, fig12.png (created); each finished "
                        "trial is kept in DIR/trials as it completes, so a rerun with the same arguments after an "
                        "interruption (Ctrl-C) runs only the missing trials; other arguments are refused; DIR/trials "
                        "is removed once the files are written; required")
    s.add_argument("--participants", type=int_at_least("--participants", 2, " (an RM-ANOVA needs two)"), default=20,
                   metavar="N", help="number of synthetic participants, each in all four conditions: "
                                     "integer >= 2 (an RM-ANOVA needs two)")
    s.add_argument("--seed", type=int_at_least("--seed"), default=0, metavar="S",
                   help=f"seed of the whole study (population, training, trials, answers): {SEED_HELP}")
    s.add_argument("--workers", type=int_at_least("--workers", 1), default=2, metavar="W",
                   help="parallel worker processes for the trials: integer >= 1 (1: all in this process); "
                        "the results do not depend on it")
    s.add_argument("--max-time", type=seconds("--max-time"), default=600.0, metavar="SECONDS",
                   help="longest trial, in simulated seconds: number >= Ts_clik (0.01 s); shorter trials make a "
                        "quick check, not the study (assembly time is then the cut)")
    add_settings(s)
    s.set_defaults(func=cmd_study)


def _calibrate_parser(sub) -> None:
    """The ``calibrate`` subcommand and its options."""
    k = _add(sub, "calibrate", "run the study's physics and refit the questionnaire response model to the paper "
             "(writes the package's hrc/assets/response_model.json unless --model says otherwise; in a "
             "checkout assets/ is a link to hrc/assets/)",
             "python -m hrc calibrate --save-study assets/study_default.csv --save-fixed assets/study_fixed_order.csv")
    k.add_argument("--participants", type=int_at_least("--participants", 2, " (an RM-ANOVA needs two)"), default=20,
                   metavar="N", help="number of synthetic participants to fit on: integer >= 2 "
                                     "(an RM-ANOVA needs two)")
    k.add_argument("--seed", type=int_at_least("--seed"), default=0, metavar="S",
                   help=f"seed of the study that is fitted: {SEED_HELP}")
    k.add_argument("--workers", type=int_at_least("--workers", 1), default=2, metavar="W",
                   help="parallel worker processes for the trials: integer >= 1 (1: all in this process)")
    k.add_argument("--model", type=Path, default=None, metavar="FILE",
                   help="JSON file for the fitted model, in an existing folder "
                        "(default: the shipped hrc/assets/response_model.json)")
    k.add_argument("--save-study", type=Path, default=None, metavar="FILE",
                   help="also write the study's trial table as CSV, in an existing folder; "
                        "hrc/assets/study_default.csv is the shipped one (default: not written)")
    k.add_argument("--save-fixed", type=Path, default=None, metavar="FILE",
                   help="also run the same participants in the fixed order C1, C2, C3, C4 (no counterbalancing) "
                        "and write that table as CSV; hrc/assets/study_fixed_order.csv is the shipped one "
                        "(default: not run)")
    add_settings(k)
    k.set_defaults(func=cmd_calibrate)


def _figures_parser(sub) -> None:
    """The ``figures`` subcommand and its options."""
    f = _add(sub, "figures", "write the control-framework diagram (Fig. 8) as PNG",
             "python -m hrc figures --out out/figures")
    f.add_argument("--out", type=out_dir, default=Path("out/figures"), metavar="DIR",
                   help="folder for fig8_control_framework.png (created)")
    f.set_defaults(func=cmd_figures)


def _fit_vref_parser(sub) -> None:
    """The ``fit-vref`` subcommand and its options."""
    v = _add(sub, "fit-vref", "refit the reference working speed v_ref(S) of eqs. (21)-(22) from two synthetic expert "
             "workers and write its Fourier series as JSON (the package's hrc/assets/v_ref.json unless --v-ref "
             "says otherwise)",
             "python -m hrc fit-vref --v-ref out/v_ref.json --seed 0")
    v.add_argument("--v-ref", type=Path, default=None, metavar="FILE",
                   help="JSON file for the fitted series, in an existing folder "
                        "(default: the shipped hrc/assets/v_ref.json)")
    v.add_argument("--seed", type=int_at_least("--seed"), default=0, metavar="S",
                   help=f"seed of the experts' hand motion: {SEED_HELP}")
    v.add_argument("--products", type=int_at_least("--products", 1), default=6, metavar="N",
                   help="products each expert assembles for the samples: integer >= 1")
    v.add_argument("--harmonics", type=int_at_least("--harmonics", 1), default=6, metavar="H",
                   help="harmonics of the Fourier series in progress S (period 1 product): integer >= 1")
    v.set_defaults(func=cmd_fit_vref)


def _power_parser(sub) -> None:
    """The ``power`` subcommand and its options."""
    w = _add(sub, "power", "estimate the power of each omnibus test against the number of participants from new "
             "participants: every replicate is a fresh seeded population run through the whole study (training, "
             "4 n closed-loop trials, questionnaire answers from the shipped response model), on a local pool or "
             "a dask cluster; the same seed gives the same curve wherever it runs",
             "python -m hrc power --ns 8,12 --reps 4 --participants-seed 0 --workers 2 --out out/power")
    w.add_argument("--ns", type=_int_list("--ns", 2, " (an RM-ANOVA needs two participants)"),
                   default="8,12,16,20,24", metavar="N,N,...",
                   help="sample sizes of the curve, in participants: comma-separated distinct integers >= 2")
    w.add_argument("--reps", type=int_at_least("--reps", 1), default=20, metavar="R",
                   help="replicates per sample size, each a fresh population and 4 n trials: integer >= 1 "
                        "(the Monte Carlo error of a power p is about sqrt(p (1 - p) / R))")
    w.add_argument("--participants-seed", type=int_at_least("--participants-seed"), default=0, metavar="S",
                   help="seed from which every replicate's population seed is derived (and so its training, "
                        f"trials and answers; hrc.study.power.power_seeds): {SEED_HELP}")
    w.add_argument("--scheduler", type=scheduler_address, default=None, metavar="ADDRESS",
                   help="address of a running dask.distributed scheduler, e.g. tcp://10.0.0.5:8786, whose workers "
                        "(with this hrc installed) run the trials (default: none, a local pool of --workers)")
    w.add_argument("--workers", type=int_at_least("--workers", 1), default=None, metavar="W",
                   help="local worker processes when there is no --scheduler: integer >= 1 (1: all in this process; "
                        "more: a dask LocalCluster on 127.0.0.1); the results do not depend on it (default: 2)")
    w.add_argument("--max-time", type=seconds("--max-time"), default=600.0, metavar="SECONDS",
                   help="longest trial, in simulated seconds: number >= Ts_clik (0.01 s); shorter trials make a "
                        "quick check, not a power estimate (assembly time is then the cut)")
    w.add_argument("--out", type=out_dir, required=True, metavar="DIR",
                   help="folder for power.csv (the curve), trials.csv (every replicate's study table) and "
                        "power.png (created); each finished trial is kept in DIR/trials as it completes, so a rerun "
                        "with the same arguments after an interruption (Ctrl-C) runs only the missing trials; other "
                        "arguments are refused; DIR/trials is removed once the files are written; required")
    add_settings(w)
    w.set_defaults(func=cmd_power)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m hrc", formatter_class=HelpFormatter,
        description="Command line of hrc: run one trial, the synthetic study, the response-model calibration,\n"
                    "draw the figures or refit v_ref; be the worker in the browser (play) and analyse a\n"
                    "class's rows (analyze). Each subcommand has its own --help; the installed\n"
                    "console script hrc is the same command.\n\n"
                    "Outputs are written atomically: a failed run leaves no half-written file in --out.\n"
                    "hrc study and hrc power keep each finished trial in --out/trials: after Ctrl-C\n"
                    "(exit code 130), the same command resumes where it stopped.",
        epilog=example("python -m hrc trial --participant 3 --condition C4 --seed 0 --out out/trial"))
    sub = p.add_subparsers(dest="command", required=True)

    _trial_parser(sub)
    _study_parser(sub)
    _calibrate_parser(sub)
    _figures_parser(sub)
    _fit_vref_parser(sub)
    _power_parser(sub)
    from .play import analysis as class_analysis
    from .play import server as play

    play.add_parser(sub)
    class_analysis.add_parser(sub)
    from .study import sensitivity

    sensitivity.add_parser(sub)
    return p


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    with interruptible():                 # SIGTERM as Ctrl-C: unwind, one line, 128 + the signal
        try:
            if getattr(args, "out", None) is not None:
                _check_out(Path(args.out))
            return args.func(args)
        except (ValueError, OSError) as err:  # bad input or an unwritable path: one clear line, no traceback
            print(f"error: {err}", file=sys.stderr)
            return 2
        except KeyboardInterrupt:
            print(f"interrupted{signal_note() or ' (Ctrl-C)'}: stopped; no half-written file is left",
                  file=sys.stderr)
            return interrupt_code()


if __name__ == "__main__":
    sys.exit(main())
