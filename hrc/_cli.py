"""The command-line helpers that ``hrc``'s subcommands share (``hrc.__main__``, ``hrc.play.server``,
``hrc.play.analysis``, and any module that declares a subcommand): argparse types that name their
option (:func:`int_at_least`, :func:`positive`, :func:`seconds`, :func:`out_dir`,
:func:`scheduler_address`) and the count bounds they enforce (:data:`LIMITS`), the help formatter and
its example line, atomic output folders (:func:`atomic_dir`), the signal handling every command
runs under (:func:`interruptible`, :func:`interrupt_code`, :func:`signal_note`), and the settings
options of every command that runs trials, ``--params FILE`` and ``--mpc-solver NAME``
(:func:`add_settings`, read by :func:`settings`).

A module of its own (issue 32) so that the subcommands declared outside ``__main__`` need not import
``__main__`` (the circle ``__main__`` <-> ``play``), and so that the record of the signal that
interrupted a command (:data:`INTERRUPT`) lives in a module imported once: ``python -m hrc`` runs
``hrc/__main__.py`` as ``__main__``, and a second import of it as ``hrc.__main__`` would have held a
second record.
"""
from __future__ import annotations

import argparse
import contextlib
import dataclasses
import os
import shutil
import signal
import tempfile
import threading
from pathlib import Path

LIMITS = {"--participants": 1000, "--population": 1_000_000, "--reps": 10_000, "--ns": 1000,
          "--products": 1000, "--harmonics": 50, "--seed": 2 ** 63 - 1}
"""Upper bound of each count option (its help says it): a study of 1000 participants is 4000 trials,
about a day on two cores; a population is drawn lazily (hrc.human.MAX_POPULATION); 10 000 replicates
give a Monte Carlo error of 0.005; v_ref's fit is of a few hundred samples per product and a few harmonics."""


def int_at_least(name: str, lo: int = 0, why: str = ""):
    """An argparse type: an integer >= ``lo`` and <= the option's bound in :data:`LIMITS` (the message
    names the option and says why)."""
    hi = LIMITS.get(name, LIMITS["--seed"] if "seed" in name else None)

    def parse(text: str) -> int:
        if len(text.strip()) > 25:            # int() of a thousand digits is slow and no count is that big
            raise argparse.ArgumentTypeError(f"{name} must be an integer of at most 20 digits, "
                                             f"got {len(text.strip())} characters")
        try:
            val = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be an integer, got {text[:40]!r}") from None
        if val < lo:
            raise argparse.ArgumentTypeError(f"{name} must be >= {lo}{why}, got {val}")
        if hi is not None and val > hi:
            raise argparse.ArgumentTypeError(f"{name} must be <= {hi} (hrc.__main__.LIMITS), got {val}")
        return val
    return parse


def seconds(name: str):
    """An argparse type: a finite number of seconds > 0 (the message names the option)."""
    return positive(name, "a number of seconds")


def positive(name: str, what: str = "a number"):
    """An argparse type: a finite number > 0 (the message names the option and ``what`` it is)."""
    def parse(text: str) -> float:
        try:
            val = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be {what}, got {text[:40]!r}") from None
        if not (val > 0 and val < float("inf")):
            raise argparse.ArgumentTypeError(f"{name} must be a finite number > 0, got {text!r}")
        return val
    return parse


def out_dir(text: str) -> Path:
    """An argparse type for ``--out``: a folder path, not empty (``''`` is not "here")."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"--out must name a folder, got {text!r} (use --out . for this folder)")
    return Path(text)


def scheduler_address(text: str) -> str:
    """An argparse type: a dask scheduler address, [tcp|tls|ws|wss|ucx://]host:port."""
    import re

    m = re.fullmatch(r"(?:(?:tcp|tls|ws|wss|ucx)://)?(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):(\d{1,5})", text.strip())
    if m is None or not 1 <= int(m.group(2)) <= 65535:
        raise argparse.ArgumentTypeError(f"--scheduler must be a dask scheduler address such as "
                                         f"tcp://10.0.0.5:8786 (host:port, port 1-65535), got {text!r}")
    return text.strip()


class HelpFormatter(argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter):
    """Descriptions and epilogs as written (line breaks kept); each option's default appended to its
    help, except for required options and for those whose None default the help text explains."""

    def _get_help_string(self, action):
        if action.required or action.default is None:
            return action.help
        return super()._get_help_string(action)


def example(line: str) -> str:
    return f"Example:\n  {line}"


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


INTERRUPT = {"signal": None}
"""The signal that interrupted an ``hrc`` command (:func:`interruptible`; None: none, or Ctrl-C through
Python's own handler)."""

_MAIN_PID = os.getpid()


def _on_signal(signum, frame) -> None:
    """SIGTERM (and SIGINT) in the command's process: raise KeyboardInterrupt, once, so that the command
    unwinds as after Ctrl-C. A process forked from it (a pool worker) ends as the signal would end it."""
    if os.getpid() != _MAIN_PID:
        signal.signal(signum, signal.SIG_DFL)
        os.kill(os.getpid(), signum)
        return
    INTERRUPT["signal"] = signum
    signal.signal(signal.SIGTERM, signal.SIG_IGN)      # the clean-up itself is not interrupted again
    raise KeyboardInterrupt(signal.Signals(signum).name)


def interrupt_code() -> int:
    """The exit code after an interruption: 128 + the signal (130 for Ctrl-C, 143 for SIGTERM)."""
    return 128 + (INTERRUPT["signal"] or signal.SIGINT)


def signal_note() -> str:
    sig = INTERRUPT["signal"]
    return "" if sig in (None, signal.SIGINT) else f" ({signal.Signals(sig).name})"


@contextlib.contextmanager
def interruptible():
    """Within: SIGTERM and SIGINT raise KeyboardInterrupt in the main thread (:func:`_on_signal`);
    the previous handlers are put back after (so a test that calls :func:`main` keeps its own)."""
    global _MAIN_PID
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _MAIN_PID, INTERRUPT["signal"] = os.getpid(), None
    old = {s: signal.signal(s, _on_signal) for s in (signal.SIGTERM, signal.SIGINT)}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


# --------------------------------------------------------------------------- settings (issue 32)
PARAMS_HELP = ("parameters as JSON, e.g. the params.json of an earlier trial (nested by group, checked on load; a "
               "field left out keeps its default; {\"mpc\": {\"backend\": \"cvxpy\"}} sends eqs. (15) and (23) "
               "through cvxpy) (default: the package's parameters, hrc.params.DEFAULT)")


def _mpc_solver_help() -> str:
    from hrc.params import MPC_SOLVERS

    names = ", ".join(MPC_SOLVERS)
    return (f"solver of the MPCs of eqs. (15) and (23), one of {names} (any case; hrc.params.MPC_SOLVERS, each "
            "at its own tolerance unless --params sets mpc.solver_tol; hrc.nmpc.solvers), over --params's "
            "mpc.solver; through the default direct backend it solves eq. (23)'s convex passes by its own API, "
            "while eq. (15) is solved exactly by an active-set iteration whatever the solver "
            "(default: --params's mpc.solver, CLARABEL unless it says otherwise)")


def mpc_solver(text: str) -> str:
    """An argparse type for ``--mpc-solver``: a solver of :data:`hrc.params.MPC_SOLVERS`, installed
    (any case); the message names the choices."""
    from hrc.params import check_solver

    name = text.strip().upper()
    try:
        return check_solver(name, "solver")
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def add_settings(p: argparse.ArgumentParser, params_help: str = PARAMS_HELP) -> None:
    """``--params FILE`` and ``--mpc-solver NAME``: the settings options of every command that runs
    trials (trial, study, calibrate, power, play); :func:`settings` reads them."""
    p.add_argument("--params", type=Path, default=None, metavar="FILE", help=params_help)
    p.add_argument("--mpc-solver", type=mpc_solver, default=None, metavar="NAME", help=_mpc_solver_help())


def settings(args):
    """The parameters a trial-running command runs under: ``--params FILE`` (default: the package's),
    then ``--mpc-solver`` over its ``mpc.solver``; ValueError naming the option for a bad file."""
    from hrc.params import DEFAULT, Params

    params = DEFAULT
    path = getattr(args, "params", None)
    if path is not None:
        if not Path(path).is_file():
            raise ValueError(f"--params {path} is invalid: no such file (a params.json, e.g. an earlier trial's)")
        params = Params.from_json(Path(path).read_bytes(), source=f"--params {path}")
    solver = getattr(args, "mpc_solver", None)
    if solver is not None and solver != params.mpc.solver:
        params = dataclasses.replace(params, mpc=dataclasses.replace(params.mpc, solver=solver))
    return params
