"""``hrc play``: be the worker. A local page shows the cell in 3D; the mouse is your hand; the robot runs the real loop.

``hrc play --condition C4 --out out/me`` starts a server on 127.0.0.1 (a free port unless
``--port``), prints its URL and serves one page: the cell drawn by meshcat's own viewer
(:class:`hrc.scene.CellScene`, whose commands are forwarded over a websocket instead of being
recorded into a file), the information screen of chapter 08 (:mod:`hrc.screen`) and, in C4,
Baxter's face with eyes that follow your hand. Behind it :class:`hrc.player.PacedTrial` runs
:class:`hrc.trial.TrialLoop` (MuJoCo, CLIK, the MPCs, RLS, trust, path selection, the protective
stop) paced to the wall clock, with :class:`hrc.player.PlayerHand` as the ``human_model``.

After the trial the page asks the ratings of :data:`hrc.classroom.RATINGS` (1-7) and, optionally, the
scores of the paper instruments (:data:`hrc.classroom.INSTRUMENTS`); on submit the row is written with
:func:`hrc.classroom.write_row` into ``--out`` (one file per participant and condition, atomically),
beside the trial's ``log.csv`` (a recorded session: :func:`hrc.scene.export_trial_html` replays it)
and a small JSON record with the loop's timing (slack per tick).

Security: the server binds 127.0.0.1 only, answers only requests whose ``Host`` is a loopback name
(127.0.0.1, localhost, [::1]; a DNS-rebinding page has its own host name there) and accepts the
websocket only from the page's own origin.
"""
from __future__ import annotations

import argparse
import asyncio
import base64
import json
import math
import os
import re
import struct
import sys
import tempfile
import threading
from importlib import resources
from pathlib import Path

import numpy as np

from . import conditions, player
from .conditions import CONDITIONS

__all__ = ["LOOPBACK_HOSTS", "CAMERA", "loopback_host", "Game", "serve", "add_parser", "cmd_play"]

LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "::1")
"""Host names the server answers to (the ``Host`` header without its port)."""
CAMERA = ((2.25, 0.30, 1.05), (0.62, 0.30, -0.12))
"""(position, target) of the camera, base frame (m): behind the worker, over the table, looking at Baxter."""
NAME_RULE = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]{0,39}")
"""A player's name (``hrc.classroom.check_name``'s rule): it names the row's file."""
_ASSETS = ("index.html", "play.js", "play.css")


def loopback_host(host: str | None) -> bool:
    """Whether a ``Host`` header (``name`` or ``name:port``, IPv6 in brackets) names this machine's loopback."""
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


class _Forward:
    """A meshcat window that packs each command (msgpack, as meshcat's own server does) into a buffer."""

    def __init__(self):
        self.buffer: list[bytes] = []

    def send(self, command):
        import umsgpack

        self.buffer.append(umsgpack.packb(command.lower()))

    def take(self) -> bytes:
        """The buffered commands as one message: each one as a 4-byte big-endian length, then its bytes."""
        out = b"".join(struct.pack(">I", len(b)) + b for b in self.buffer)
        self.buffer.clear()
        return out


def moving_links(sc) -> list[str]:
    """Links of ``sc`` (a :class:`hrc.scene.CellScene`) whose pose depends on the working arm's joints."""
    from . import baxter

    a, b = sc.link_poses(baxter.NEUTRAL), sc.link_poses(baxter.NEUTRAL + 0.3)
    return [n for n in sc.link_names if not np.allclose(a[n], b[n], atol=1e-9)]


def _frame_all(blobs) -> bytes:
    return b"".join(struct.pack(">I", len(b)) + b for b in blobs)


class Game:
    """One person playing one condition: the scene, the paced loop, and what the page is told.

    Built before the server starts (the scene's meshes and the MuJoCo cell take a few seconds).
    ``broadcast(kind, payload)`` is set by the server; :meth:`frame` and :meth:`ended` run on the
    server's thread (the loop thread only hands them snapshots)."""

    def __init__(self, condition: str, out: Path, name: str, params, time_scale: float = 1.0, seed: int = 0,
                 assembly_time: float | None = None, max_time: float = 900.0, sequence: str = "C1-C2-C3-C4"):
        from . import human, paths, scene, trial

        self.cond = conditions.get(condition)
        self.out, self.name, self.params, self.seed = Path(out), name, params, int(seed)
        self.time_scale, self.max_time = float(time_scale), float(max_time)
        self.sequence = check_sequence(sequence)
        self.order = sequence.split("-").index(self.cond.name) + 1
        self.participant = human.mean_participant(params)
        asm = params.human.assembly_time_mean if assembly_time is None else assembly_time
        self.hand = player.PlayerHand(params, asm)
        self.loop = trial.TrialLoop(self.participant, self.cond, self.seed, params, human_model=self.hand)
        self.scene = sc = scene.CellScene(params=params, paths=paths.library(params), camera=CAMERA[0], target=CAMERA[1])
        self.part_names = player.robot_part_names(params)
        self.plates = [f"face_plate_{i}" for i in range(params.task.N_p)]
        for p in self.part_names + self.plates:
            sc.set_part(p, self.loop.cell.part_pos(p))
        self._plate_home = {p: self.loop.cell.part_pos(p) for p in self.plates}
        if not self.cond.faces:
            sc.vis[sc.ROOT]["face"].set_property("visible", False)
        sc.set_arm(self.loop.cell.arm_q())
        self.moving = moving_links(sc)
        self.forward = _Forward()
        sc.window.forward = self.forward      # from now on every change also goes to the page
        self.state: dict | None = None
        self.status = "ready"                 # ready -> running -> form -> saved
        self.paced: player.PacedTrial | None = None
        self.result = None
        self.files: list[Path] = []
        self.broadcast = lambda kind, payload: None
        self.call_soon = lambda fn, *a: fn(*a)
        self.finished = threading.Event()
        self.url: str | None = None
        self.address: tuple | None = None

    # -- what a new page gets
    def scene_bytes(self) -> bytes:
        w = self.scene.window
        order = {"set_object": 0, "set_property": 1, "set_transform": 1, "set_animation": 2}
        keys = sorted(w.commands, key=lambda k: order.get(k[0], 1))
        return _frame_all(w.commands[k] for k in keys)

    def init_message(self) -> dict:
        from . import classroom, faces, screen

        c, p = self.params.cell, self.params
        face_png = ({e: base64.b64encode(faces.face_png(e)).decode("ascii") for e in ("happy", "worried", "bored")}
                    if self.cond.faces else {})
        return {
            "type": "init", "condition": self.cond.name, "label": self.cond.label, "status": self.status,
            "autonomous": self.cond.autonomous, "faces": self.cond.faces, "name": self.name,
            "screen": [{"key": k, "label": screen.LABELS[k], "color": screen.COLORS[k]} for k in self.cond.screen],
            "plane_z": self.hand.z, "bin": self.hand.bin[:2].tolist(), "ws": self.hand.ws[:2].tolist(),
            "bin_radius": player.BIN_RADIUS, "ws_radius": player.WS_RADIUS, "L_S": p.emotion.L_S,
            "N_p": p.task.N_p, "r": p.task.r, "assembly_time": self.hand.assembly_time,
            "wheel": self.hand.wheel_speed() if not self.cond.autonomous else None,
            "table": {"center": list(c.table_center), "size": list(c.table_size[:2])},
            "face_png": face_png, "form": _form_spec(classroom), "time_scale": self.time_scale,
        }

    # -- the page's requests
    def handle(self, msg: dict) -> dict | None:
        """One message from the page; returns a reply for that page only (or None)."""
        kind = msg.get("type")
        try:
            if kind == "move":
                self.hand.point(msg["x"], msg["y"])
            elif kind == "click":
                self.hand.click(msg.get("x"), msg.get("y"))
            elif kind == "wheel":
                if self.cond.autonomous:
                    return None                  # the wheel does nothing in C2-C4
                self.hand.turn_wheel(int(np.sign(msg["clicks"])))
            elif kind == "start":
                self.start()
            elif kind == "submit":
                return self.submit(msg.get("ratings") or {}, msg.get("instruments") or {})
            else:
                return {"type": "error", "message": f"unknown message type {kind!r}"}
        except (KeyError, TypeError, ValueError) as err:
            return {"type": "error", "message": str(err)}
        return None

    def close(self) -> None:
        """Stop serving (from any thread): the loop is stopped and no row is written."""
        self.finished.set()

    def start(self) -> None:
        if self.status != "ready":
            return
        self.status = "running"
        self.paced = player.PacedTrial(self.loop, self.time_scale, self.max_time,
                                       on_frame=lambda snap: self.call_soon(self.frame, snap),
                                       on_end=lambda: self.call_soon(self.ended))
        self.paced.start()
        self.broadcast("status", {"type": "status", "status": self.status})

    # -- the loop's frames, on the server thread
    def frame(self, snap: dict) -> None:
        sc = self.scene
        poses = sc.link_poses(snap["q"])
        for n in self.moving:
            sc.vis[sc.ROOT]["robot"][n].set_transform(poses[n])
        sc.set_hand(snap["hand"])
        for p in self.part_names:
            sc.set_part(p, snap["parts"][p])
        self._plates(snap)
        if self.cond.faces:
            sc.set_face(snap["expression"], snap["hand_est"] or snap["hand"])
        if self.paced is not None and self.paced.slack:
            snap["slack_ms"] = float(self.paced.slack[-1] * 1e3)
        snap.pop("parts")
        snap["type"] = "state"
        self.state = snap
        self.broadcast("scene", self.forward.take())
        self.broadcast("state", snap)

    def _plates(self, snap: dict) -> None:
        """Where the face plates are drawn (the cell's plates stay in their bin: the worker's plate is the page's)."""
        k = snap["products_done"]
        hand = np.asarray(snap["hand"])
        for i, p in enumerate(self.plates):
            if i < k or (i == k and snap["c_h"] >= 2 * k + 2):    # placed: on the pad at the worker's spot
                pos = [self.hand.ws[0], self.hand.ws[1] - 0.03 * (k - i), self.params.cell.table_top_z + 0.01]
            elif i == k and snap["carrying"]:
                pos = (hand - [0.0, 0.0, 0.03]).tolist()
            else:
                pos = self._plate_home[p]
            self.scene.set_part(p, pos)

    def ended(self) -> None:
        paced = self.paced
        if paced.error is not None:
            self.status = "error"
            self.broadcast("state", {"type": "error", "message": f"the trial loop failed: {paced.error!r}"})
            self.finished.set()
            return
        self.result = paced.result
        self.status = "form"
        m, timing = self.result.measures, paced.slack_summary
        print(f"trial over: finished={m['finished']} v_avg={m['v_avg']:.3f} assembly_time={m['assembly_time_s']:.1f} s "
              f"safety_stops={m['safety_stops']}; slack per tick: median {timing['slack_median_ms']:.2f} ms, "
              f"1st percentile {timing['slack_p01_ms']:.2f} ms ({timing['ticks']} ticks)", flush=True)
        ev = self.result.events
        self.broadcast("state", {"type": "done", "status": self.status, "timing": timing,
                                 "measures": {k: m[k] for k in ("finished", "v_avg", "assembly_time_s", "safety_stops",
                                                                "time_stopped_s", "min_distance_m")},
                                 "safety_stops": ev.loc[ev["kind"] == "safety_stop", "t"].tolist()})

    # -- the form
    def submit(self, ratings: dict, instruments: dict) -> dict:
        if self.status != "form":
            return {"type": "error", "message": f"nothing to submit now (the trial is {self.status})"}
        paths = save_session(self, ratings, instruments)
        self.files = paths
        self.status = "saved"
        print("saved: " + ", ".join(str(p) for p in paths), flush=True)
        self.finished.set()
        return {"type": "saved", "status": self.status, "files": [str(p) for p in paths]}


def _form_spec(classroom) -> dict:
    """The form's questions, from :mod:`hrc.classroom`: the ratings (integers lo..hi, 1..7) and the
    optional scores of the paper instruments (their ranges and how each is scored)."""
    return {"ratings": [{"key": k, "question": r.question, "low": r.low, "high": r.high, "lo": r.lo, "hi": r.hi}
                        for k, r in classroom.RATINGS.items()],
            "instruments": [{"key": k, "name": i.name, "lo": i.lo, "hi": i.hi, "scoring": i.scoring}
                            for k, i in classroom.INSTRUMENTS.items()]}


def _atomic_write(path: Path, data: bytes) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def session_dir(out: Path, name: str, condition: str) -> Path:
    """Folder of one played condition's recording, ``OUT/sessions/NAME_C4`` (``log.csv``, ``run.json``):
    beside, not among, the rows (``hrc analyze OUT`` reads every ``OUT/*.csv`` as a row)."""
    return Path(out) / "sessions" / f"{name}_{condition}"


def save_session(game: Game, ratings: dict, instruments: dict) -> list[Path]:
    """Write the row (:func:`hrc.classroom.make_row`, :func:`hrc.classroom.write_row`: ``OUT/NAME_C4.csv``),
    then the trial's log and its record (:func:`session_dir`), each file atomically. A bad answer
    raises ValueError before anything is written."""
    from . import classroom

    res, cond = game.result, game.cond
    ins = {k: v for k, v in (instruments or {}).items() if v is not None and v != ""}   # left empty: not filled
    ident = {"T_min": game.params.mpc.T_min} if cond.uses_trust else {}
    row = classroom.make_row(res.measures, player=game.name, condition=cond.name, order=game.order,
                             sequence=game.sequence, trial_seed=game.seed, ratings=ratings, instruments=ins, **ident)
    rec = session_dir(game.out, game.name, cond.name)
    rec.mkdir(parents=True, exist_ok=True)
    log_path = rec / "log.csv"
    _atomic_write(log_path, res.log.to_csv(index=False).encode())
    record = {"what": "one condition played in the browser (hrc play); log.csv is the trial log of hrc.trial "
                      "(hrc.trial.LOG_COLUMNS); in C4 hrc.scene.export_trial_html(pandas.read_csv('log.csv'), 'replay.html') "
                      "replays it (in C1-C3 no face was shown: its emotion column is empty)",
              "player": game.name, "condition": cond.name, "order": game.order, "sequence": game.sequence,
              "seed": game.seed, "time_scale": game.time_scale,
              "assembly_time_s": game.hand.assembly_time, "timing": game.paced.slack_summary,
              "events": res.events.to_dict(orient="records"), "params": json.loads(game.params.to_json())}
    run_path = rec / "run.json"
    _atomic_write(run_path, (json.dumps(record, indent=2, default=_plain) + "\n").encode())
    row_path = Path(classroom.write_row(game.out, row))       # last: a row exists only with its recording
    return [row_path, log_path, run_path]


def _plain(x):
    if isinstance(x, np.generic):
        return x.item()
    raise TypeError(type(x).__name__)


# --------------------------------------------------------------------------- the server
def _make_app(game: Game, port_box: list):
    import tornado.web
    import tornado.websocket

    class Guarded(tornado.web.RequestHandler):
        def prepare(self):
            if not loopback_host(self.request.host):
                raise tornado.web.HTTPError(403, reason="Host must be a loopback name")

        def set_default_headers(self):
            self.set_header("Cache-Control", "no-store")
            self.set_header("X-Content-Type-Options", "nosniff")

    class Page(Guarded):
        def get(self):
            self.set_header("Content-Type", "text/html; charset=utf-8")
            self.write(_asset("index.html"))

    class Static(Guarded):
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

    clients: set = set()

    class Socket(tornado.websocket.WebSocketHandler):
        def prepare(self):
            if not loopback_host(self.request.host):
                raise tornado.web.HTTPError(403, reason="Host must be a loopback name")

        def check_origin(self, origin):
            port = port_box[0]
            return origin in (f"http://127.0.0.1:{port}", f"http://localhost:{port}", f"http://[::1]:{port}")

        def open(self):
            clients.add(self)
            self.write_message(json.dumps(game.init_message()))
            self.write_message(game.scene_bytes(), binary=True)
            if game.state is not None:
                self.write_message(json.dumps(game.state))

        def on_message(self, message):
            try:
                msg = json.loads(message)
                if not isinstance(msg, dict):
                    raise ValueError("a message must be a JSON object")
            except ValueError as err:
                self.write_message(json.dumps({"type": "error", "message": f"bad message: {err}"}))
                return
            reply = game.handle(msg)
            if reply is not None:
                self.write_message(json.dumps(reply))

        def on_close(self):
            clients.discard(self)

    def broadcast(kind, payload):
        data, binary = (payload, True) if kind == "scene" else (json.dumps(payload), False)
        if binary and not data:
            return
        for c in list(clients):
            try:
                c.write_message(data, binary=binary)
            except tornado.websocket.WebSocketClosedError:
                clients.discard(c)

    game.broadcast = broadcast
    return tornado.web.Application([(r"/", Page), (r"/(meshcat\.js|play\.js|play\.css)", Static), (r"/ws", Socket)])


async def _serve_async(game: Game, port: int, on_ready=None) -> None:
    import tornado.httpserver
    import tornado.ioloop
    import tornado.netutil

    sockets = tornado.netutil.bind_sockets(port, address="127.0.0.1")
    game.address = sockets[0].getsockname()[:2]
    port_box = [game.address[1]]
    app = _make_app(game, port_box)
    server = tornado.httpserver.HTTPServer(app)
    server.add_sockets(sockets)
    io = tornado.ioloop.IOLoop.current()
    game.call_soon = io.add_callback         # thread-safe: the loop thread's frames run here
    game.url = url = f"http://127.0.0.1:{port_box[0]}/"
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
    asyncio.run(_serve_async(game, port, on_ready))


# --------------------------------------------------------------------------- the command line
def _positive(option: str):
    def parse(text: str) -> float:
        try:
            val = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{option} must be a number, got {text!r}") from None
        if not (val > 0 and math.isfinite(val)):
            raise argparse.ArgumentTypeError(f"{option} must be a finite number > 0, got {text!r}")
        return val
    return parse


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


def check_sequence(sequence) -> str:
    """A player's order of the four conditions, e.g. ``"C1-C2-C4-C3"`` (each once, joined by '-')."""
    parts = sequence.split("-") if isinstance(sequence, str) else None
    if parts is None or sorted(parts) != sorted(CONDITIONS):
        raise ValueError(f"--sequence {sequence!r} is invalid: must name each of {', '.join(CONDITIONS)} once, "
                         "joined by '-' (e.g. C1-C2-C4-C3)")
    return sequence


def _out(text: str) -> Path:
    if not text.strip():
        raise argparse.ArgumentTypeError(f"--out must name a folder, got {text!r} (use --out . for this folder)")
    return Path(text)


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``play`` to the subcommands of ``python -m hrc``."""
    p = subparsers.add_parser(
        "play", help="be the worker: play one condition in the browser (the mouse is your hand) and save your ratings",
        description="Be the worker: a local page (127.0.0.1 only) shows the cell in 3D; the mouse over the table is "
                    "your hand, a click grasps at the human bin and places at the workspace, holding the hand there "
                    "assembles; in C1 the mouse wheel is Baxter's wrist wheel. The robot runs the real trial loop in "
                    "real time. After the trial a short form asks your ratings; the row, the trial's log and its "
                    "timing are written into --out.",
        epilog="Example:\n  python -m hrc play --condition C4 --out out/me --name ana",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--condition", choices=CONDITIONS, required=True,
                   help="experimental condition: C1 manual speed wheel, C2 pHRI MPC, C3 trust MPC, C4 trust MPC with "
                        "the faces shown; required")
    p.add_argument("--out", type=_out, required=True, metavar="DIR",
                   help="folder for NAME_COND row, NAME_COND_log.csv and NAME_COND_run.json (created); required")
    p.add_argument("--name", type=_name, default="player", metavar="NAME",
                   help="participant name or code, used in the row and the file names (default: player)")
    p.add_argument("--sequence", default="C1-C2-C3-C4", metavar="SEQ",
                   help="the order in which you play the four conditions, e.g. C1-C2-C4-C3 (hrc.classroom.class_orders "
                        "gives each student a Williams order); the row's order is --condition's place in it "
                        "(default: C1-C2-C3-C4)")
    p.add_argument("--port", type=_port, default=0, metavar="P",
                   help="port on 127.0.0.1: 0 for a free one (default), or 1024 .. 65535")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the motion capture and physics streams "
                   "(default: 0)")
    p.add_argument("--params", type=Path, default=None, metavar="FILE",
                   help="parameters as JSON (e.g. {\"task\": {\"N_p\": 1}} for a one-console trial; default: the "
                        "package's)")
    p.add_argument("--assembly-time", type=_positive("--assembly-time"), default=None, metavar="SECONDS",
                   help="holding time at the workspace to assemble one console (default: the population mean, "
                        "params.human.assembly_time_mean)")
    p.add_argument("--time-scale", type=_positive("--time-scale"), default=1.0, metavar="X",
                   help="FOR TESTS ONLY: run the clock X times faster than real time (default 1: real time)")
    p.set_defaults(func=cmd_play)
    return p


def check_args(args):
    """The checks before any work; returns the parameters."""
    from .params import DEFAULT, Params

    params = DEFAULT
    if args.params is not None:
        if not Path(args.params).is_file():
            raise ValueError(f"--params {args.params} is invalid: no such file")
        params = Params.from_json(Path(args.params).read_text(), source=f"--params {args.params}")
    if isinstance(args.seed, bool) or args.seed < 0:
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
    try:
        params = check_args(args)
        game = Game(args.condition, args.out, args.name, params, time_scale=args.time_scale, seed=args.seed,
                    assembly_time=args.assembly_time, sequence=args.sequence)
        serve(game, args.port, on_ready)
    except (ValueError, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("stopped (Ctrl-C): no row written", file=sys.stderr)
        return 130
    if game.status != "saved":
        print(f"error: the trial ended without a row ({game.status})", file=sys.stderr)
        return 1
    return 0
