"""``hrc play``: be the worker. A local page shows the cell in 3D; the mouse is your hand; the robot runs the real loop.

``hrc play --condition C4 --out out/me`` starts a server on 127.0.0.1 (a free port unless
``--port``), prints its URL and serves one page: the cell drawn by meshcat's own viewer
(:class:`hrc.scene.cell_scene.CellScene`, whose commands are forwarded over a websocket instead of being
recorded into a file), the information screen of chapter 08 (:mod:`hrc.screen`) and, in C4,
Baxter's face with eyes that follow your hand. Behind it :class:`hrc.play.player.PacedTrial` runs
:class:`hrc.trial.loop.TrialLoop` (MuJoCo, CLIK, the MPCs, RLS, trust, path selection, the protective
stop) paced to the wall clock, with :class:`hrc.play.player.PlayerHand` as the ``human_model``.

After the trial the page asks the ratings of :data:`hrc.play.classroom.RATINGS` (1-7) and, optionally, the
scores of the paper instruments (:data:`hrc.play.classroom.INSTRUMENTS`); on submit the row is written with
:func:`hrc.play.classroom.write_row` into ``--out`` (one file per participant and condition, atomically),
beside the trial's ``log.csv`` (a recorded session: :func:`hrc.scene.cell_scene.export_trial_html` replays it)
and a small JSON record with the loop's timing (slack per tick).

Security: the server binds 127.0.0.1 only, answers only requests whose ``Host`` is a loopback name
(127.0.0.1, localhost, [::1]; a DNS-rebinding page has its own host name there) and accepts the
websocket only from the page's own origin.
"""
from __future__ import annotations

import argparse
import asyncio
import json
import os
import re
import sys
import textwrap
from importlib import resources
from pathlib import Path

import tornado.web
import tornado.websocket

from .. import _checks
from ..conditions import CONDITIONS
from .session import CAMERA, Game, check_sequence, session_dir  # noqa: F401  (hrc.play.server.Game, ...)

__all__ = ["LOOPBACK_HOSTS", "CAMERA", "loopback_host", "Game", "serve", "add_parser", "cmd_play"]

LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "::1")
"""Host names the server answers to (the ``Host`` header without its port)."""
NAME_RULE = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]{0,39}")
"""A player's name (``hrc.play.classroom.check_name``'s rule): it names the row's file."""
_ASSETS = ("index.html", "play.js", "play.css")


def loopback_host(host: str | None) -> bool:
    """Whether a ``Host`` header (``name`` or ``name:port``, IPv6 in brackets) names this machine's loopback."""
    if host is not None and not isinstance(host, str):
        raise ValueError(f"host = {host!r:.80} is invalid: must be a Host header (a str) or None, not {_checks.kind(host)}")
    if not host:
        return False
    host = host.strip().lower()
    if host.startswith("["):
        name = host[1:host.find("]")] if "]" in host else ""
    else:
        name = host.rsplit(":", 1)[0] if host.count(":") == 1 else host
    return name in LOOPBACK_HOSTS


def _asset(name: str) -> bytes:
    return (resources.files("hrc") / "assets" / "play" / name).read_bytes()


def _meshcat_js() -> bytes:
    import meshcat

    return (Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js").read_bytes()


# --------------------------------------------------------------------------- the server
def _send(socket, data, binary: bool = False) -> None:
    """``socket.write_message``; a page that closed meanwhile is not an error (its future's exception is taken)."""
    import tornado.websocket

    try:
        fut = socket.write_message(data, binary=binary)
    except tornado.websocket.WebSocketClosedError:
        return
    if fut is not None:
        fut.add_done_callback(lambda f: f.cancelled() or f.exception())


CSP = ("default-src 'self'; script-src 'self'; connect-src 'self'; img-src 'self' data: blob:; "
       "style-src 'self' 'unsafe-inline'; frame-ancestors 'none'; base-uri 'none'; form-action 'none'")
"""The page's Content-Security-Policy: only this server's own scripts and websocket ('self' covers
ws:// to the same host and port), textures from data: and blob: URLs (the faces), no framing."""


class _Guarded(tornado.web.RequestHandler):
    """Every page request: refused unless its Host is a loopback name (DNS rebinding); no caching."""

    def prepare(self):
        if not loopback_host(self.request.host):
            raise tornado.web.HTTPError(403, reason="Host must be a loopback name")

    def set_default_headers(self):
        self.set_header("Cache-Control", "no-store")
        self.set_header("X-Content-Type-Options", "nosniff")
        self.set_header("Content-Security-Policy", CSP)


class _Page(_Guarded):
    def get(self):
        self.set_header("Content-Type", "text/html; charset=utf-8")
        self.write(_asset("index.html"))


class _Static(_Guarded):
    TYPES = {"js": "application/javascript", "css": "text/css"}

    def get(self, name):
        if name == "meshcat.js":
            data = _meshcat_js()
        elif name in _ASSETS:
            data = _asset(name)
        else:
            raise tornado.web.HTTPError(404)
        self.set_header("Content-Type", self.TYPES[name.rsplit(".", 1)[1]] + "; charset=utf-8")
        self.write(data)


class _Hub:
    """The open websockets of one game, on the server's ``port``; :meth:`broadcast` is the game's."""

    def __init__(self, port: int):
        self.port, self.clients = port, set()

    def broadcast(self, kind, payload) -> None:
        data, binary = (payload, True) if kind in ("scene", "poses") else (json.dumps(payload), False)
        if binary and not data:
            return
        for c in list(self.clients):
            try:
                _send(c, data, binary=binary)
            except tornado.websocket.WebSocketClosedError:
                self.clients.discard(c)


class _Socket(tornado.websocket.WebSocketHandler):
    """The page's one websocket: refused unless Host is loopback and Origin is the page's own."""

    def initialize(self, game: Game, hub: _Hub):
        self.game, self.hub = game, hub

    def prepare(self):
        if not loopback_host(self.request.host):
            raise tornado.web.HTTPError(403, reason="Host must be a loopback name")

    def check_origin(self, origin):
        port = self.hub.port
        return origin in (f"http://127.0.0.1:{port}", f"http://localhost:{port}", f"http://[::1]:{port}")

    def open(self):
        self.hub.clients.add(self)
        _send(self, json.dumps(self.game.init_message()))
        _send(self, self.game.scene_bytes(), binary=True)
        poses = getattr(self.game, "pose_bytes", lambda: b"")()     # where the moving parts are now
        if poses:
            _send(self, poses, binary=True)
        if self.game.state is not None:
            _send(self, json.dumps(self.game.state))

    def on_message(self, message):
        try:                                   # the one JSON door: size, depth, digits, finite numbers
            msg = _checks.json_document(message, "the page's message", max_bytes=MAX_MESSAGE_BYTES, max_depth=4)
            if not isinstance(msg, dict):
                raise ValueError(f"the page's message: must be a JSON object, not {_checks.kind(msg)}")
        except ValueError as err:
            _send(self, json.dumps({"type": "error", "message": f"bad message: {_checks.clip(err, 200)}"}))
            return
        reply = self.game.handle(msg)
        if reply is not None:
            _send(self, json.dumps(reply))

    def on_close(self):
        self.hub.clients.discard(self)


MAX_MESSAGE_BYTES = 64 * 1024
"""The largest websocket message the page may send (its largest, the form, is under 1 kB); a larger one
closes the connection (tornado's ``websocket_max_message_size``, code 1009) and is never echoed."""


def _make_app(game: Game, port: int):
    hub = _Hub(port)
    game.broadcast = hub.broadcast
    return tornado.web.Application([(r"/", _Page), (r"/(meshcat\.js|play\.js|play\.css)", _Static),
                                    (r"/ws", _Socket, {"game": game, "hub": hub})],
                                   websocket_max_message_size=MAX_MESSAGE_BYTES)


async def _serve_async(game: Game, port: int, on_ready=None) -> None:
    import tornado.httpserver
    import tornado.ioloop
    import tornado.netutil

    sockets = tornado.netutil.bind_sockets(port, address="127.0.0.1")
    game.address = sockets[0].getsockname()[:2]
    port = game.address[1]
    app = _make_app(game, port)
    server = tornado.httpserver.HTTPServer(app)
    server.add_sockets(sockets)
    io = tornado.ioloop.IOLoop.current()
    game.call_soon = io.add_callback         # thread-safe: the loop thread's frames run here
    game.url = url = f"http://127.0.0.1:{port}/"
    print(f"hrc play {game.cond.name}: open {url} in a browser (Ctrl-C stops)", flush=True)
    if on_ready is not None:
        on_ready(game)
    try:
        while not game.finished.is_set():
            await asyncio.sleep(0.05)
        await asyncio.sleep(0.5)             # let the last replies reach the page
    finally:
        if game.paced is not None:
            game.paced.stop()
            game.paced.join(timeout=5)
        server.stop()
        await server.close_all_connections()


def serve(game: Game, port: int = 0, on_ready=None) -> None:
    """Serve ``game`` on 127.0.0.1:``port`` (0: a free port) until its row is saved, the loop fails or
    :meth:`Game.close` is called; ``on_ready(game)`` is called once it listens (``game.url``, ``game.address``)."""
    if not isinstance(game, Game):
        raise ValueError(f"game = {game!r:.80} is invalid: must be an hrc.play.server.Game, not {_checks.kind(game)}")
    port = _checks.integer(port, "port", 0)
    if not (port == 0 or 1024 <= port <= 65535):
        raise ValueError(f"port = {port} is invalid: must be 0 (a free port) or in 1024 .. 65535")
    if on_ready is not None and not callable(on_ready):
        raise ValueError(f"on_ready = {on_ready!r:.80} is invalid: must be callable (called with the game) or None")
    asyncio.run(_serve_async(game, port, on_ready))


# --------------------------------------------------------------------------- the command line
def _port(text: str) -> int:
    try:
        val = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--port must be an integer, got {text!r}") from None
    if not (val == 0 or 1024 <= val <= 65535):
        raise argparse.ArgumentTypeError(f"--port must be 0 (a free port) or in 1024 .. 65535, got {val}")
    return val


def _name(text: str) -> str:
    from . import classroom

    if not NAME_RULE.fullmatch(text):
        raise argparse.ArgumentTypeError(f"--name {classroom.NAME_RULE} (it names the files), got {text!r}")
    return text


def _out(text: str) -> Path:
    if not text.strip():
        raise argparse.ArgumentTypeError(f"--out must name a folder, got {text!r} (use --out . for this folder)")
    return Path(text)


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``play`` to the subcommands of ``python -m hrc``."""
    from .._cli import HelpFormatter, add_settings, example, int_at_least, positive

    if not isinstance(subparsers, argparse._SubParsersAction):
        raise ValueError(f"subparsers = {subparsers!r:.80} is invalid: must be what ArgumentParser.add_subparsers() "
                         f"returns, not {_checks.kind(subparsers)}")
    p = subparsers.add_parser(
        "play", help="be the worker: play one condition in the browser (the mouse is your hand) and save your ratings",
        description=textwrap.fill("Be the worker: a local page (127.0.0.1 only) shows the cell in 3D; the mouse over the table is "
                    "your hand, a click grasps at the human bin and places at the workspace, holding the hand there "
                    "assembles; in C1 the mouse wheel is Baxter's wrist wheel. The robot runs the real trial loop in "
                    "real time. After the trial a short form asks your ratings; the row, the trial's log and its "
                    "timing are written into --out.", 78),
        epilog=example("python -m hrc play --condition C4 --out out/me --name ana"),
        formatter_class=HelpFormatter)
    p.add_argument("--condition", choices=CONDITIONS, required=True,
                   help="experimental condition: C1 manual speed wheel, C2 pHRI MPC, C3 trust MPC, C4 trust MPC with "
                        "the faces shown; required")
    p.add_argument("--out", type=_out, required=True, metavar="DIR",
                   help="folder for your row NAME_COND.csv (hrc.play.classroom's columns; hrc analyze reads it) and the "
                        "recording sessions/NAME_COND/log.csv and run.json (created); required")
    p.add_argument("--name", type=_name, default="player", metavar="NAME",
                   help="participant name or code, used in the row and the file names")
    p.add_argument("--sequence", default="C1-C2-C3-C4", metavar="SEQ",
                   help="the order in which you play the four conditions, e.g. C1-C2-C4-C3 (hrc.play.classroom.class_orders "
                        "gives each student a Williams order); the row's order is --condition's place in it")
    p.add_argument("--port", type=_port, default=0, metavar="P",
                   help="port on 127.0.0.1: 0 for a free one, or 1024 .. 65535")
    p.add_argument("--seed", type=int_at_least("--seed"), default=0, metavar="S", help="seed of the motion capture and physics streams, "
                   "integer >= 0")
    add_settings(p, "parameters as JSON (e.g. {\"task\": {\"N_p\": 1}} for a one-console trial) "
                    "(default: the package's)")          # --params and --mpc-solver, as every trial command
    p.add_argument("--assembly-time", type=positive("--assembly-time"), default=None, metavar="SECONDS",
                   help="holding time at the workspace to assemble one console, s "
                        "(default: the population mean, params.human.assembly_time_mean)")
    p.add_argument("--time-scale", type=positive("--time-scale"), default=1.0, metavar="X",
                   help="FOR TESTS ONLY: run the clock X times faster than real time (1: real time)")
    p.set_defaults(func=cmd_play)
    return p


_ARGS = ("condition", "out", "name", "sequence", "port", "seed", "params", "assembly_time", "time_scale")
"""The attributes of ``hrc play``'s namespace (its options)."""


def _check_namespace(args) -> None:
    if not isinstance(args, argparse.Namespace) or not all(hasattr(args, k) for k in _ARGS):
        raise ValueError(f"args = {args!r:.80} is invalid: must be the argparse.Namespace of `hrc play` "
                         f"(with {', '.join(_ARGS)})")


def check_args(args):
    """The checks before any work; returns the parameters."""
    from .._cli import settings

    _check_namespace(args)
    params = settings(args)                 # --params, then --mpc-solver
    if isinstance(args.seed, bool) or args.seed < 0 or args.seed > 2 ** 63 - 1:
        raise ValueError(f"--seed {args.seed} is invalid: must be an integer >= 0")
    out = Path(args.out)
    for p in (out, *out.parents):
        if p.exists():
            if not p.is_dir():
                raise ValueError(f"--out {out} is invalid: {p} exists and is not a folder")
            if not os.access(p, os.W_OK | os.X_OK):
                raise ValueError(f"--out {out} is invalid: cannot write in {p}")
            break
    check_sequence(args.sequence)
    row = out / f"{args.name}_{args.condition}.csv"
    for taken in (row, session_dir(out, args.name, args.condition)):
        if taken.exists():
            raise ValueError(f"--out {out} is invalid: {taken} exists (player {args.name!r} has played "
                             f"{args.condition} there; choose another --name or --out)")
    return params


def cmd_play(args, on_ready=None) -> int:
    """``hrc play``: 0 when the row is saved, 2 on bad input (one line on stderr), 130 on Ctrl-C."""
    _check_namespace(args)
    try:
        params = check_args(args)
        game = Game(args.condition, args.out, args.name, params, time_scale=args.time_scale, seed=args.seed,
                    assembly_time=args.assembly_time, sequence=args.sequence)
        serve(game, args.port, on_ready)
    except (ValueError, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:              # Ctrl-C, or SIGTERM through hrc._cli.interruptible
        from .._cli import interrupt_code, signal_note

        print(f"stopped ({signal_note().strip(' ()') or 'Ctrl-C'}): no row written", file=sys.stderr)
        return interrupt_code()
    if game.status != "saved":
        print(f"error: the trial ended without a row ({game.status})", file=sys.stderr)
        return 1
    return 0
