"""Start JupyterLab on the student edition (what make lab runs): python -m hrc.book.lab [--edition E] [--port P] [--no-browser].

``make lab`` (``--edition student``, the default) serves ``_build/lab/student``: the chapters
without their solutions, in plain Jupyter markdown, written first if missing or older than their
chapter (seconds; ``hrc.book.booktools.lab_edition``). ``make lab EDITION=instructor`` serves
``_build/lab/instructor``, a copy of the chapters with their solutions shown. Both folders lie
outside ``chapters/``: a student's work, and JupyterLab's autosave, never touch the sources. A
notebook the student has edited is never overwritten: when its chapter changes, the new version
is written beside it as ``NN_title.updated.ipynb``. ``--notebook-dir DIR`` serves DIR as it is.

The server listens on 127.0.0.1 only, with a fresh random token. It gets --allow-root when, and
only when, it runs as root (as it does in most containers, where JupyterLab otherwise refuses to
start). Once the server answers, the URL with its token is printed. Ctrl-C stops it (JupyterLab
asks for confirmation; a second Ctrl-C stops it at once). Any further arguments go to jupyter lab.
"""
from __future__ import annotations

import argparse
import os
import secrets
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

HOST = "127.0.0.1"
CHAPTERS = Path(__file__).resolve().parents[2] / "chapters"
LAB = Path(__file__).resolve().parents[2] / "_build" / "lab"
EDITIONS = ("student", "instructor")


def _port(port, name: str, allow_zero: bool = False) -> int:
    """A TCP port: an integer in [1, 65535] (0, "any free port", only where ``allow_zero``)."""
    lo = 0 if allow_zero else 1
    if isinstance(port, (bool,)) or not isinstance(port, int) or not lo <= port <= 65535:
        raise ValueError(f"{name} = {port!r} is invalid: must be an integer port in [{lo}, 65535]")
    return port


def _host(host) -> str:
    if not (isinstance(host, str) and host.strip()):
        raise ValueError(f"host = {host!r} is invalid: must be a host name or address (a string)")
    return host


def port_is_free(port: int, host: str = HOST) -> bool:
    """True if a server could listen on ``port`` now (as tornado does, with SO_REUSEADDR)."""
    _port(port, "port", allow_zero=True)
    _host(host)
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, port))
        except OSError:
            return False
    return True


def free_port(host: str = HOST) -> int:
    """A port on ``host`` that nothing listens on now (the OS picks it)."""
    _host(host)
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return s.getsockname()[1]


def command(port: int, root_dir: Path = LAB / "student", *, open_browser: bool = True, extra=()) -> list[str]:
    """The jupyter lab command line: 127.0.0.1, exactly ``port`` (no silent move to another one),
    ``root_dir`` as the notebook folder, and --allow-root only when running as root."""
    _port(port, "port")
    if not isinstance(root_dir, (str, os.PathLike)) or not str(root_dir).strip():
        raise ValueError(f"root_dir = {root_dir!r} is invalid: must be a folder path")
    if not isinstance(open_browser, bool):
        raise ValueError(f"open_browser = {open_browser!r} is invalid: must be True or False")
    if isinstance(extra, (str, bytes)) or not all(isinstance(x, str) for x in extra):
        raise ValueError(f"extra = {extra!r} is invalid: must be a list of command-line arguments (strings)")
    cmd = [sys.executable, "-m", "jupyterlab", f"--ip={HOST}", f"--port={port}", "--port-retries=0",
           f"--notebook-dir={root_dir}"]
    if not open_browser:
        cmd.append("--no-browser")
    if os.geteuid() == 0:
        cmd.append("--allow-root")
    return cmd + list(extra)


def url(port: int, token: str, path: str = "lab") -> str:
    """The address of the running lab, with its token."""
    _port(port, "port")
    for name, v in (("token", token), ("path", path)):
        if not (isinstance(v, str) and v and v.isprintable() and " " not in v):
            raise ValueError(f"{name} = {v!r} is invalid: must be a non-empty string without spaces")
    return f"http://{HOST}:{port}/{path}?token={token}"


def wait_ready(proc: subprocess.Popen, port: int, token: str, timeout: float = 120.0) -> bool:
    """True once the server answers /api/status; False if it exits or ``timeout`` s pass first."""
    if not callable(getattr(proc, "poll", None)):
        raise ValueError(f"proc = {proc!r:.80} is invalid: must be the subprocess.Popen of the lab server")
    _port(port, "port")
    if not (isinstance(timeout, (int, float)) and not isinstance(timeout, bool) and 0 < timeout <= 3600):
        raise ValueError(f"timeout = {timeout!r} is invalid: must be a number of seconds in (0, 3600]")
    url(port, token)                             # checks token
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        try:
            with urllib.request.urlopen(url(port, token, "api/status"), timeout=2) as resp:
                if resp.status == 200:
                    return True
        except (urllib.error.URLError, OSError):
            pass
        time.sleep(0.3)
    return False


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m hrc.book.lab", description=__doc__.splitlines()[0])
    ap.add_argument("--port", type=int, default=8888,
                    help="TCP port on 127.0.0.1; if it is taken, a free one is used instead (default: 8888)")
    ap.add_argument("--no-browser", action="store_true", help="do not open a web browser")
    ap.add_argument("--edition", choices=EDITIONS, default="student",
                    help="student: the chapters without solutions (default); instructor: with them. Served from "
                         "_build/lab/EDITION, brought up to date first (a student's edited notebook is kept)")
    ap.add_argument("--notebook-dir", type=Path, default=None,
                    help="serve this folder as it is instead of an edition")
    args, extra = ap.parse_known_args(argv)
    if args.notebook_dir is None:
        from .booktools import lab_edition

        args.notebook_dir = lab_edition(args.edition, LAB / args.edition)
    elif not args.notebook_dir.is_dir():
        ap.error(f"--notebook-dir {args.notebook_dir}: no such folder")
    port = args.port
    if not port_is_free(port):
        port = free_port()
        print(f"hrc.book.lab: port {args.port} is taken, using {port}", flush=True)
    token = secrets.token_hex(24)
    env = dict(os.environ, JUPYTER_TOKEN=token)       # in the environment, not on the command line (ps)
    proc = subprocess.Popen(command(port, args.notebook_dir, open_browser=not args.no_browser, extra=extra), env=env)
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches JupyterLab, which handles it
    signal.signal(signal.SIGTERM, lambda *_: proc.terminate())
    try:
        if wait_ready(proc, port, token):
            what = f"the {args.edition} edition in " if args.notebook_dir == LAB / args.edition else ""
            print(f"\nJupyterLab is serving {what}{args.notebook_dir} at\n\n    {url(port, token)}\n\n"
                  "Open that URL (it carries the token). Stop with Ctrl-C.\n", flush=True)
        elif proc.poll() is None:
            print(f"hrc.book.lab: JupyterLab did not answer on port {port}; see its log above", file=sys.stderr)
        return proc.wait()
    finally:
        _stop(proc)
        signal.signal(signal.SIGINT, previous)


if __name__ == "__main__":
    sys.exit(main())
