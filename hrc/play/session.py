"""One person playing one condition in the browser: the scene, the paced loop, the page's messages, the saved files.

No web code here (:mod:`hrc.play.server` serves it): :class:`Game` builds the cell's
:class:`hrc.scene.cell_scene.CellScene` (its recorded commands are what a new page gets; a later change of
what is shown, the hand's or a face's visibility, is also packed, msgpack as meshcat's own server sends
it, for the websocket; what moves, the arm's links, the hand, the parts and the pupils, goes to the page
as one binary block of poses per frame, :data:`FRAME_DT` apart and right after an input), the
:class:`hrc.trial.loop.TrialLoop` with :class:`hrc.play.player.PlayerHand` as its worker, and runs it with
:class:`hrc.play.player.PacedTrial`; it answers the page's messages (mouse, clicks, wheel, start, the
form) and, on submit, :func:`save_session` writes the row and the recording.
"""
from __future__ import annotations

import base64
import json
import math
import os
import struct
import threading
from pathlib import Path

import numpy as np

from .. import _checks, conditions
from ..conditions import CONDITIONS
from . import player

__all__ = ["CAMERA", "FRAME_DT", "PLAY_DECIMATE", "POSE_MAGIC", "Game", "moving_links", "check_sequence",
           "session_dir", "save_session"]

CAMERA = ((2.25, 0.30, 1.05), (0.62, 0.30, -0.12))
"""(position, target) of the camera, base frame (m): behind the worker, over the table, looking at Baxter."""

FRAME_DT = 1.0 / 30.0
"""chosen: the page is sent the scene 30 times a second (every third or fourth 10 ms tick), the frame rate
it is to keep; the 100 Hz loop runs on, and an input (a move, a click, a wheel notch) also gets the frame
after the next tick (:meth:`hrc.play.player.PacedTrial.poke`), so that it shows without waiting (issue 29)."""

PLAY_DECIMATE = 0.025
"""chosen: the page's meshes, clustered on a 25 mm grid (the replays' 8 mm gives 85 k triangles, this
17 k): Baxter covers about a sixth of the page's height from the worker's camera, so the finer grid's
detail is a few pixels, and software WebGL (a 2-core machine without a GPU) draws the coarse one about
3 times faster (issue 29)."""

POSE_MAGIC = b"HRCP"
"""The first 4 bytes of a pose block (then a little-endian uint32 n and n 4x4 float32 poses, column-major):
never the start of a command block, whose first 4 bytes are a command's length (far below 0x48524350)."""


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
    """Links of ``sc`` (a :class:`hrc.scene.cell_scene.CellScene`) whose pose depends on the working arm's joints."""
    from .. import baxter
    from ..scene.cell_scene import CellScene

    if not isinstance(sc, CellScene):
        raise ValueError(f"sc = {sc!r:.80} is invalid: must be an hrc.scene.cell_scene.CellScene, not {_checks.kind(sc)}")
    a, b = sc.link_poses(baxter.NEUTRAL), sc.link_poses(baxter.NEUTRAL + 0.3)
    return [n for n in sc.link_names if not np.allclose(a[n], b[n], atol=1e-9)]


def _translation(p) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


def _frame_all(blobs) -> bytes:
    return b"".join(struct.pack(">I", len(b)) + b for b in blobs)


class Game:
    """One person playing one condition: the scene, the paced loop, and what the page is told.

    Built before the server starts (the scene's meshes and the MuJoCo cell take a few seconds).
    ``broadcast(kind, payload)`` is set by the server; :meth:`frame` and :meth:`ended` run on the
    server's thread (the loop thread only hands them snapshots)."""

    def __init__(self, condition: str, out: Path, name: str, params, time_scale: float = 1.0, seed: int = 0,
                 assembly_time: float | None = None, max_time: float = 900.0, sequence: str = "C1-C2-C3-C4"):
        from .. import faces, human, paths
        from ..scene import cell_scene as scene
        from ..trial import loop as trial

        self.cond = conditions.get(condition)
        self.out, self.name, self.params, self.seed = Path(out), name, params, int(seed)
        self.time_scale, self.max_time = float(time_scale), float(max_time)
        self.sequence = check_sequence(sequence)
        self.order = sequence.split("-").index(self.cond.name) + 1
        self.participant = human.mean_participant(params)
        asm = params.human.assembly_time_mean if assembly_time is None else assembly_time
        self.hand = player.PlayerHand(params, asm)
        self.loop = trial.TrialLoop(self.participant, self.cond, self.seed, params, human_model=self.hand)
        self.scene = sc = scene.CellScene(params=params, paths=paths.library(params), camera=CAMERA[0], target=CAMERA[1],
                                          decimate=PLAY_DECIMATE)
        self.part_names = player.robot_part_names(params)
        self.plates = [f"face_plate_{i}" for i in range(params.task.N_p)]
        for p in self.part_names + self.plates:
            sc.set_part(p, self.loop.cell.part_pos(p))
        self._plate_home = {p: self.loop.cell.part_pos(p) for p in self.plates}
        if not self.cond.faces:
            sc.vis[sc.ROOT]["face"].set_property("visible", False)
        sc.set_arm(self.loop.cell.arm_q())
        self.moving = moving_links(sc)
        root = sc.vis[sc.ROOT]
        self.pose_paths = ([root["robot"][n].path.lower() for n in self.moving] + [root["hand"].path.lower()]
                           + [root["parts"][p].path.lower() for p in self.part_names + self.plates]
                           + ([root["face"][f"pupil{i}"].path.lower() for i in range(2)] if self.cond.faces else []))
        """The meshcat paths of a pose block's poses, in its order (the page is told them in init)."""
        self._face_pose = faces.display_pose()
        self._hand_visible, self._hand_T, self._expression = True, np.eye(4), "happy"
        self._poses = b""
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

    def pose_bytes(self) -> bytes:
        """The newest pose block (b"" before the first frame): a new page gets it after :meth:`scene_bytes`."""
        return self._poses

    def init_message(self) -> dict:
        from .. import faces, screen
        from . import classroom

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
            "pose_paths": self.pose_paths,
        }

    # -- the page's requests
    def handle(self, msg: dict) -> dict | None:
        """One message from the page; returns a reply for that page only (or None)."""
        if not isinstance(msg, dict):
            raise ValueError(f"msg = {msg!r:.80} is invalid: must be a dict (the page's JSON object), "
                             f"not {_checks.kind(msg)}")
        kind = msg.get("type")
        if not isinstance(kind, str) or kind not in MESSAGES:
            return {"type": "error", "message": f"unknown message type {_checks.short(kind, 40)}: the types are "
                                                f"{', '.join(MESSAGES)}"}
        missing = [k for k in MESSAGES[kind] if k not in msg]
        if missing:
            return {"type": "error", "message": f"a {kind} message needs {' and '.join(MESSAGES[kind])} "
                                                f"({_FIELDS[kind]}); missing {', '.join(missing)}"}
        try:
            if kind == "move":
                self.hand.point(msg["x"], msg["y"])
            elif kind == "click":
                self.hand.click(msg.get("x"), msg.get("y"))
            elif kind == "wheel":
                if self.cond.autonomous:
                    return None                  # the wheel does nothing in C2-C4
                self.hand.turn_wheel(int(np.sign(_checks.number(msg["clicks"], "clicks"))))
            elif kind == "start":
                self.start()
            elif kind == "submit":
                return self.submit(msg.get("ratings") or {}, msg.get("instruments") or {})
            if kind in ("move", "click", "wheel") and getattr(self, "paced", None) is not None:
                self.paced.poke()                # the next tick's frame goes to the page at once
        except (KeyError, TypeError, ValueError) as err:
            return {"type": "error", "message": _checks.clip(err, 300)}
        except OSError as err:                   # --out not writable: the page is told; the form stays for a retry
            return {"type": "error", "message": f"the row could not be written into {self.out} "
                                                f"({err.strerror or type(err).__name__}); fix the folder and "
                                                "submit again"}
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
                                       on_end=lambda: self.call_soon(self.ended), frame_dt=FRAME_DT)
        self.paced.start()
        self.broadcast("status", {"type": "status", "status": self.status})

    # -- the loop's frames, on the server thread
    def frame(self, snap: dict) -> None:
        if not isinstance(snap, dict) or not _SNAP_KEYS <= snap.keys():
            raise ValueError(f"snap = {snap!r:.80} is invalid: must be a dict from hrc.play.player.snapshot "
                             f"(with {', '.join(sorted(_SNAP_KEYS))})")
        sc = self.scene
        from .. import baxter, faces

        baxter.set_arm(sc.robot, snap["q"])                      # the moving links only (not all 38)
        mats = [sc.robot.get_T_world_frame(n) for n in self.moving]
        hand = snap["hand"]
        visible = hand is not None and all(math.isfinite(v) for v in hand)
        if visible != self._hand_visible:                        # shown or hidden: a command (rare)
            self._hand_visible = visible
            sc.set_hand(hand if visible else None)
        if visible:
            self._hand_T = _translation(hand)
        mats.append(self._hand_T)
        mats += [_translation(snap["parts"][p]) for p in self.part_names]
        mats += [_translation(p) for p in self._plates(snap)]
        if self.cond.faces:
            if snap["expression"] != self._expression:
                self._expression = snap["expression"]
                for e in ("happy", "worried", "bored"):
                    sc.vis[sc.ROOT]["face"][e].set_property("visible", e == self._expression)
            mats += sc.pupil_transforms(faces.pupil_offset(snap["hand_est"] or hand, self._face_pose))
        block = np.asarray(mats, dtype="<f4").transpose(0, 2, 1)   # column-major, as three.js's fromArray reads
        self._poses = POSE_MAGIC + struct.pack("<I", len(mats)) + block.tobytes()
        if self.paced is not None and self.paced.slack:
            snap["slack_ms"] = float(self.paced.slack[-1] * 1e3)
        snap.pop("parts")
        snap["type"] = "state"
        self.state = snap
        commands = self.forward.take()
        if commands:
            self.broadcast("scene", commands)
        self.broadcast("poses", self._poses)
        self.broadcast("state", snap)

    def _plates(self, snap: dict) -> list:
        """Where the face plates are drawn (the cell's plates stay in their bin: the worker's plate is the page's)."""
        k = snap["products_done"]
        hand = np.asarray(snap["hand"])
        out = []
        for i, p in enumerate(self.plates):
            if i < k or (i == k and snap["c_h"] >= 2 * k + 2):    # placed: on the pad at the worker's spot
                pos = [self.hand.ws[0], self.hand.ws[1] - 0.03 * (k - i), self.params.cell.table_top_z + 0.01]
            elif i == k and snap["carrying"]:
                pos = (hand - [0.0, 0.0, 0.03]).tolist()
            else:
                pos = self._plate_home[p]
            out.append(pos)
        return out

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
        stops = player.stop_episodes(self.result.log, ev)
        counts = {r: sum(1 for e in stops if e["reason"] == r) for r in ("hand too close", "tracking lost")}
        self.broadcast("state", {"type": "done", "status": self.status, "timing": timing,
                                 "measures": {k: m[k] for k in ("finished", "v_avg", "assembly_time_s", "safety_stops",
                                                                "time_stopped_s", "min_distance_m")},
                                 "safety_stops": ev.loc[ev["kind"] == "safety_stop", "t"].tolist(),
                                 "stops": stops, "stop_counts": counts})

    # -- the form
    def submit(self, ratings: dict, instruments: dict) -> dict:
        _check_answers(ratings, instruments)
        if self.status != "form":
            return {"type": "error", "message": f"nothing to submit now (the trial is {self.status})"}
        paths = save_session(self, ratings, instruments)
        self.files = paths
        self.status = "saved"
        print("saved: " + ", ".join(str(p) for p in paths), flush=True)
        self.finished.set()
        return {"type": "saved", "status": self.status, "files": [str(p) for p in paths]}


MESSAGES = {"move": ("x", "y"), "click": (), "wheel": ("clicks",), "start": (), "submit": ("ratings",)}
"""The page's message types and the fields each must carry."""
_FIELDS = {"move": "table coordinates in m, base frame", "click": "", "wheel": "wheel clicks, + faster",
           "start": "", "submit": "the ratings by name, 1-7"}

_SNAP_KEYS = frozenset({"q", "hand", "hand_est", "parts", "expression", "products_done", "c_h", "carrying"})
"""What :meth:`Game.frame` reads of a snapshot (:func:`hrc.play.player.snapshot` has them all)."""


def _check_answers(ratings, instruments) -> None:
    if not isinstance(ratings, dict):
        raise ValueError(f"ratings = {ratings!r:.80} is invalid: must be a dict of the answers by name "
                         f"(hrc.play.classroom.RATINGS), not {_checks.kind(ratings)}")
    if instruments is not None and not isinstance(instruments, dict):
        raise ValueError(f"instruments = {instruments!r:.80} is invalid: must be a dict of scores by column "
                         f"(hrc.play.classroom.INSTRUMENTS) or None, not {_checks.kind(instruments)}")


def _form_spec(classroom) -> dict:
    """The form's questions, from :mod:`hrc.play.classroom`: the ratings (integers lo..hi, 1..7) and the
    optional scores of the paper instruments (their ranges and how each is scored)."""
    return {"ratings": [{"key": k, "question": r.question, "low": r.low, "high": r.high, "lo": r.lo, "hi": r.hi}
                        for k, r in classroom.RATINGS.items()],
            "instruments": [{"key": k, "name": i.name, "lo": i.lo, "hi": i.hi, "scoring": i.scoring}
                            for k, i in classroom.INSTRUMENTS.items()]}


def _atomic_write(path: Path, data: bytes) -> None:
    from ..study.resume import write_atomic

    write_atomic(path, data)        # whole or absent, with the user's umask (not mkstemp's 0600)


def session_dir(out: Path, name: str, condition: str) -> Path:
    """Folder of one played condition's recording, ``OUT/sessions/NAME_C4`` (``log.csv``, ``run.json``):
    beside, not among, the rows (``hrc analyze OUT`` reads every ``OUT/*.csv`` as a row)."""
    from .classroom import check_name

    if not isinstance(out, (str, os.PathLike)) or (isinstance(out, str) and not out.strip()):
        raise ValueError(f"out = {out!r:.80} is invalid: must name a folder (a non-empty str or a path)")
    check_name(name, "name")
    _checks.choice(condition, "condition", CONDITIONS)
    return Path(out) / "sessions" / f"{name}_{condition}"


def save_session(game: Game, ratings: dict, instruments: dict) -> list[Path]:
    """Write the row (:func:`hrc.play.classroom.make_row`, :func:`hrc.play.classroom.write_row`: ``OUT/NAME_C4.csv``),
    then the trial's log and its record (:func:`session_dir`), each file atomically. A bad answer
    raises ValueError before anything is written."""
    from . import classroom

    if not isinstance(game, Game):
        raise ValueError(f"game = {game!r:.80} is invalid: must be an hrc.play.server.Game, not {_checks.kind(game)}")
    if game.result is None:
        raise ValueError("game is invalid: its trial has not ended (no result to save yet)")
    _check_answers(ratings, instruments)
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


def check_sequence(sequence) -> str:
    """A player's order of the four conditions, e.g. ``"C1-C2-C4-C3"`` (each once, joined by '-')."""
    parts = sequence.split("-") if isinstance(sequence, str) else None
    if parts is None or sorted(parts) != sorted(CONDITIONS):
        raise ValueError(f"--sequence {sequence!r} is invalid: must name each of {', '.join(CONDITIONS)} once, "
                         "joined by '-' (e.g. C1-C2-C4-C3)")
    return sequence
