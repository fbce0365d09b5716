"""hrc play: the mouse-driven hand, the paced loop, the command line, the server's guards, and two
whole trials played in a real browser (Debian's chromium driven by playwright, offline).

The browser trials use a shorter task than a class plays, so the file runs in about a minute or
two: ``--params`` with ``{"task": {"N_p": 1}}`` (one console instead of three), ``--assembly-time 2``
(2 s of holding instead of the population's 12 s) and ``--time-scale 2`` (the clock twice as
fast). The scripted "person" reads the page's own test API (``window.hrcPlay``): it asks
``tableToScreen(x, y)`` for the pixel of a table point and moves the real mouse there.
"""
import argparse
import http.client
import json
import math
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from hrc import human
from hrc.book import browser
from hrc.params import DEFAULT
from hrc.play import classroom, player
from hrc.play import server as play


# --------------------------------------------------------------------------- the hand, without a browser
class _Ctx:
    def __init__(self, parts=0):
        self.parts_delivered = parts


def _run(hand, n, ctx, dt=0.01):
    for _ in range(n):
        p = hand.step(dt, ctx)
    return p


def test_player_hand_does_the_task_of_section_vd():
    """One console by clicks and holding: c_h counts arrivals at the bin and back (eq. 14), the line
    flips with it, and each of the r = 2 stages needs assembly_time / r of holding = 100 ticks of 10 ms."""
    hand = player.PlayerHand(DEFAULT, assembly_time=2.0)
    ws, bin_ = hand.ws, np.array(DEFAULT.cell.human_bin)          # the player's spot: safe by geometry
    assert hand.phase == "reach_out" and hand.c_h == 0
    np.testing.assert_allclose(hand.line[0], ws)
    hand.click(*bin_[:2])
    _run(hand, 30, _Ctx())                 # 0.33 m at 2 m/s: there after 17 ticks
    assert hand.phase == "reach_back" and hand.c_h == 1
    np.testing.assert_allclose(hand.line[1], ws)        # now bin -> workspace
    hand.click(*bin_[:2])                  # a click away from the workspace does nothing
    _run(hand, 5, _Ctx())
    assert hand.phase == "reach_back"
    hand.click(*ws[:2])
    _run(hand, 30, _Ctx())
    assert hand.phase == "wait" and hand.c_h == 2
    _run(hand, 10, _Ctx(parts=0))          # no part yet: waits
    assert hand.phase == "wait"
    hand.step(0.01, _Ctx(parts=1))         # the first part is in: assembling starts (no time yet)
    assert hand.phase == "assemble" and hand.held == 0.0
    _run(hand, 99, _Ctx(parts=1))
    assert hand.phase == "assemble" and hand.assembly_fraction == pytest.approx(0.99)
    _run(hand, 1, _Ctx(parts=1))
    assert hand.phase == "wait" and hand.stage == 1      # stage 1 of 2 done: waits for the second part
    hand.step(0.01, _Ctx(parts=2))
    hand.point(*bin_[:2])                  # hand away from the workspace: assembly pauses
    _run(hand, 50, _Ctx(parts=2))
    assert hand.phase == "assemble" and hand.held < 0.1
    hand.point(*ws[:2])
    _run(hand, 120, _Ctx(parts=2))
    assert hand.products_done == 1 and hand.phase == "reach_out"


def test_player_hand_follows_the_mouse_at_most_hand_speed():
    hand = player.PlayerHand(DEFAULT)
    start = hand.position
    hand.point(start[0] - 0.3, start[1] - 0.4)     # 0.5 m away: 25 ticks of 2 cm at 2 m/s
    p = _run(hand, 24, _Ctx())
    assert np.linalg.norm(p - start) == pytest.approx(0.48, abs=1e-12)
    p = _run(hand, 1, _Ctx())
    np.testing.assert_allclose(p, [start[0] - 0.3, start[1] - 0.4, player.hand_plane_z()], atol=1e-12)
    hand.point(10.0, -10.0)                        # off the table: clipped to its edge
    (x0, y0), (sx, sy, _) = DEFAULT.cell.table_center, DEFAULT.cell.table_size
    np.testing.assert_allclose(hand._target[:2], [x0 + sx / 2, y0 - sy / 2])
    with pytest.raises(ValueError, match=r"x = nan is invalid"):
        hand.point(math.nan, 0.0)


def test_player_wheel_clicks_and_limits():
    hand = player.PlayerHand(DEFAULT, wheel_start=0.5)
    assert hand.turn_wheel(1) == pytest.approx(0.6)
    assert hand.turn_wheel(-3) == pytest.approx(0.3)
    assert hand.turn_wheel(-10) == pytest.approx(DEFAULT.human.wheel_step)  # never below one click
    assert hand.turn_wheel(20) == 1.0
    with pytest.raises(ValueError, match=r"clicks = 0.5 is invalid: must be an integer"):
        hand.turn_wheel(0.5)


def test_slack_summary_by_hand():
    # 100 ticks with slack 0..99 ms: median 49.5 ms; numpy's linear 1st percentile = 0.99 ms; none late
    s = player.slack_summary(np.arange(100) / 1000.0)
    assert s["slack_median_ms"] == pytest.approx(49.5)
    assert s["slack_p01_ms"] == pytest.approx(0.99)
    assert s["late_fraction"] == 0.0 and s["ticks"] == 100
    assert player.slack_summary([-0.001, 0.002])["late_fraction"] == 0.5


def test_paced_trial_runs_the_real_loop_and_records_every_tick():
    """A C2 trial of a scripted player (stays at the workspace), paced at 50x for 1 simulated second:
    100 ticks, each with its slack; the log is the trial loop's, row for row."""
    from hrc.trial import loop as trial

    hand = player.PlayerHand(DEFAULT)
    loop = trial.TrialLoop(human.mean_participant(), trial.conditions.get("C2"), 0, DEFAULT, human_model=hand)
    frames = []
    ended = threading.Event()
    paced = player.PacedTrial(loop, time_scale=50.0, max_time=1.0, on_frame=frames.append, on_end=ended.set)
    paced.start()
    paced.join(timeout=120)
    assert ended.is_set() and paced.error is None
    assert len(paced.slack) == 100 and len(paced.result.log) == 100
    assert paced.result.measures["finished"] is False                 # one second is not a trial
    assert list(paced.result.events["kind"]).count("timeout") == 1
    assert frames and frames[-1]["t"] <= 0.99 + 1e-9
    assert set(paced.result.log["human_phase"]) == {"reach_out"}


def test_a_poke_gets_the_frame_after_the_next_tick():
    """Frames come at most every frame_dt (here 1000 s: only the first tick's), except that a poke (the
    page's input) gets the frame after the very next tick: 2 frames, 10 ms of simulated time apart."""
    from hrc.trial import loop as trial

    loop = trial.TrialLoop(human.mean_participant(), trial.conditions.get("C2"), 0, DEFAULT,
                           human_model=player.PlayerHand(DEFAULT))
    frames = []

    def on_frame(snap):
        frames.append(snap["t"])
        if len(frames) == 1:
            paced.poke()

    paced = player.PacedTrial(loop, time_scale=50.0, max_time=0.2, on_frame=on_frame, frame_dt=1000.0)
    paced.start()
    paced.join(timeout=120)
    assert paced.error is None and len(paced.slack) == 20
    assert len(frames) == 2 and frames[1] - frames[0] == pytest.approx(DEFAULT.control.Ts_clik)


# --------------------------------------------------------------------------- the command line
def _args(*argv):
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers()
    play.add_parser(sub)
    return ap.parse_args(["play", *argv])


@pytest.mark.parametrize("argv, message", [
    (["--condition", "C2", "--out", "{tmp}/o", "--sequence", "C1-C2-C3"], r"--sequence 'C1-C2-C3' is invalid"),
    (["--condition", "C2", "--out", "{tmp}/file/o"], r"--out .* is invalid: .*file exists and is not a folder"),
    (["--condition", "C2", "--out", "{tmp}/o", "--params", "{tmp}/none.json"], r"--params .* is invalid: no such file"),
    (["--condition", "C2", "--out", "{tmp}/taken", "--name", "ana"], r"ana_C2.csv exists"),
])
def test_cmd_play_refuses_bad_input_before_any_work(tmp_path, capsys, argv, message):
    (tmp_path / "file").write_text("x")
    (tmp_path / "taken").mkdir()
    (tmp_path / "taken" / "ana_C2.csv").write_text("x")
    args = _args(*[a.replace("{tmp}", str(tmp_path)) for a in argv])
    assert play.cmd_play(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ")
    import re
    assert re.search(message, err[0]), err[0]


@pytest.mark.parametrize("argv, message", [
    (["--condition", "no-such-condition", "--out", "o"], "invalid choice: 'no-such-condition'"),
    (["--condition", "C1", "--out", "o", "--name", "a b"], "--name must be 1-40 letters"),
    (["--condition", "C1", "--out", "o", "--time-scale", "0"], "--time-scale must be a finite number > 0"),
    (["--condition", "C1", "--out", "o", "--port", "80"], "--port must be 0"),
    (["--condition", "C1", "--out", ""], "--out must name a folder"),
])
def test_play_options_are_checked_by_the_parser(capsys, argv, message):
    with pytest.raises(SystemExit) as e:
        _args(*argv)
    assert e.value.code == 2
    assert message in capsys.readouterr().err


def test_time_scale_help_says_tests_only(capsys):
    with pytest.raises(SystemExit):
        _args("--help")
    assert "FOR TESTS ONLY" in capsys.readouterr().out


def test_loopback_host_rule():
    for ok in ("127.0.0.1:8000", "localhost:1", "LOCALHOST", "[::1]:8000", "127.0.0.1"):
        assert play.loopback_host(ok), ok
    for bad in ("evil.example:8000", "127.0.0.1.evil.example", "localhost.evil", "10.0.0.1:80", "", None,
                "[::2]:80", "0.0.0.0:80"):
        assert not play.loopback_host(bad), bad


# --------------------------------------------------------------------------- in the browser
needs_browser = pytest.mark.skipif(not browser.available(), reason=f"{browser.CHROMIUM} missing (make chromium)")
PARAMS = {"task": {"N_p": 1}}
RATINGS = {"effort": 3, "rushed": 5, "trust": 6, "ease": 2}


def _free_port():
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Session:
    """``cmd_play`` in a thread (through the tiny argparse), its URL and exit code."""

    def __init__(self, tmp: Path, condition: str, name: str = "tester", scale: float = 2.0):
        (tmp / "params.json").write_text(json.dumps(PARAMS))
        self.out, self.port = tmp / "out", _free_port()
        self.args = _args("--condition", condition, "--out", str(self.out), "--name", name, "--params",
                          str(tmp / "params.json"), "--assembly-time", "2", "--time-scale", str(scale),
                          "--port", str(self.port), "--sequence", "C2-C4-C1-C3")
        self.games, self.rc = [], []
        self.thread = threading.Thread(target=lambda: self.rc.append(play.cmd_play(self.args, on_ready=self.games.append)),
                                       daemon=True)
        self.thread.start()
        t_end = time.monotonic() + 180
        while not self.games:
            assert self.thread.is_alive() or self.games, f"hrc play exited with {self.rc}"
            assert time.monotonic() < t_end, "hrc play did not start"
            time.sleep(0.1)
        self.game = self.games[0]
        self.url = self.game.url

    def close(self):
        self.game.close()
        self.thread.join(timeout=30)


@pytest.fixture(scope="module")
def chromium():
    from playwright.sync_api import sync_playwright

    flags = [f for f in browser.FLAGS if f != "--headless"]          # offline: nothing resolves off loopback
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=browser.CHROMIUM, args=flags, headless=True)
        yield b
        b.close()


def _wait(page, expression: str, timeout: float) -> None:
    """Poll ``expression`` until it is true. page.evaluate runs through the DevTools protocol, which the
    page's Content-Security-Policy does not govern; wait_for_function evaluates a string inside the page,
    which the policy (no 'unsafe-eval') rightly refuses."""
    t_end = time.monotonic() + timeout
    while not page.evaluate(expression):
        assert time.monotonic() < t_end, f"not true within {timeout} s: {expression}"
        time.sleep(0.05)


def _open(chromium, session):
    page = chromium.new_page(viewport={"width": 960, "height": 640})
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(session.url)
    _wait(page, "window.hrcPlay && hrcPlay.ready()", 60)
    return page, errors


def _move(page, x, y):
    px, py = page.evaluate(f"hrcPlay.tableToScreen({x}, {y})")
    page.mouse.move(px, py)
    return px, py


def _near(a, b, r):
    return math.hypot(a[0] - b[0], a[1] - b[1]) <= r


def _play(page, chase_gripper=False, timeout=150.0):
    """The scripted worker: click in the bin (the hand grasps when it gets there), click at the
    workspace, hold there. With ``chase_gripper`` it first puts the hand under the gripper and
    follows it (to the robot bin and its pick) until the protective stop fires, and returns what
    the page showed then (else None)."""
    init = page.evaluate("hrcPlay.init()")
    page.click("#start")
    seen_stop, t_end = None, time.monotonic() + timeout
    while page.evaluate("hrcPlay.status()") != "form":
        assert time.monotonic() < t_end, f"trial not over: {page.evaluate('hrcPlay.state()')}"
        # the state and what the page shows for it, read together
        now = page.evaluate("""() => ({st: hrcPlay.state(), banner: !document.getElementById('stop').hidden,
                                       banner_text: document.getElementById('stop').textContent,
                                       worried_face: document.getElementById('face').src.endsWith(hrcPlay.init().face_png.worried)})""")
        st = now["st"]
        if st is None:
            time.sleep(0.05)
            continue
        # the page draws the face and the banner from the state it last got: wait (chasing on) until
        # one reading has the stop, the worried face and the banner together, however loaded the machine
        if chase_gripper and seen_stop is None and st["stop"] and st["hand_est"] is not None and (
                now["worried_face"] and now["banner"]):
            seen_stop = now
        ph = st["phase"]
        if chase_gripper and seen_stop is None and st["robot_phase"] != "done":
            _move(page, st["ee"][0], st["ee"][1])
        elif ph == "reach_out":
            page.mouse.click(*_move(page, *init["bin"]))
        elif ph == "reach_back":
            page.mouse.click(*_move(page, *init["ws"]))
        else:
            _move(page, *init["ws"])
        time.sleep(0.02)
    return seen_stop


def _submit(page, ratings):
    for k, v in ratings.items():
        page.check(f'input[name="rating-{k}"][value="{v}"]')
    page.click("#instruments-box summary")          # the optional paper scores are folded away
    page.fill("#ins-trust_jian", "4.5")
    page.click("#submit")
    _wait(page, "hrcPlay.status() === 'saved'", 30)


def _check_row(session, condition, ratings):
    row_file = session.out / f"tester_{condition}.csv"
    assert row_file.is_file()
    df = classroom.read_rows(row_file)
    assert len(df) == 1
    r = df.iloc[0]
    assert r["condition"] == condition and r["player"] == "tester"
    assert r["sequence"] == "C2-C4-C1-C3" and r["order"] == "C2-C4-C1-C3".split("-").index(condition) + 1
    assert bool(r["finished"])
    assert 0.0 < r["v_avg"] <= DEFAULT.mpc.v_bar_R
    assert 0.0 < r["assembly_time_s"] < math.inf
    for k, v in ratings.items():
        assert r[classroom.RATINGS[k].column] == v
    assert r["trust_jian"] == 4.5 and math.isnan(r["workload_tlx"])
    rec = play.session_dir(session.out, "tester", condition)
    log = pd.read_csv(rec / "log.csv")
    assert log["c_h"].iloc[-1] == 2 and log["parts_delivered"].iloc[-1] == DEFAULT.task.r
    run = json.loads((rec / "run.json").read_text())
    # the row's assembly time is the tick at which the worker finished (the human_done event)
    done = [e["t"] for e in run["events"] if e["kind"] == "human_done"]
    assert len(done) == 1 and r["assembly_time_s"] == pytest.approx(done[0], abs=1e-4)
    return r, log, run


def _request(port, path, headers):
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
    c.request("GET", path, headers=headers)      # an explicit Host replaces http.client's own
    resp = c.getresponse()
    body = resp.read() if resp.status != 101 else b""
    c.close()
    return resp.status, body


def _upgrade(port, host, origin):
    """The websocket handshake by hand (RFC 6455): the status the server answers."""
    return _request(port, "/ws", {"Host": host, "Origin": origin, "Upgrade": "websocket", "Connection": "Upgrade",
                                  "Sec-WebSocket-Key": "dGhlIHNhbXBsZSBub25jZQ==", "Sec-WebSocket-Version": "13"})[0]


@pytest.fixture(scope="module")
def c1_session(tmp_path_factory):
    """One C1 session shared by the server-guard test and the wheel test (a Game takes ~10 s to build);
    closed without a row at the end."""
    s = Session(tmp_path_factory.mktemp("c1"), "C1", scale=1.0)
    yield s
    s.close()
    assert s.rc == [1] and not (s.out / "tester_C1.csv").exists()     # closed without a row: not a success


def test_server_refuses_foreign_host_and_origin(c1_session):
    s = c1_session
    here, own = f"127.0.0.1:{s.port}", f"http://127.0.0.1:{s.port}"
    assert s.game.address == ("127.0.0.1", s.port)            # bound to loopback only
    status, body = _request(s.port, "/", {"Host": here})
    assert status == 200 and b"meshcat.js" in body
    assert _request(s.port, "/", {"Host": f"localhost:{s.port}"})[0] == 200
    status, body = _request(s.port, "/meshcat.js", {"Host": here})
    assert status == 200 and b"MeshCat" in body                # served from the installed meshcat, no CDN
    for host in (f"evil.example:{s.port}", f"127.0.0.1.evil.example:{s.port}", "evil.example"):
        assert _request(s.port, "/", {"Host": host})[0] == 403, host      # DNS rebinding
        assert _request(s.port, "/play.js", {"Host": host})[0] == 403, host
    assert _upgrade(s.port, here, own) == 101                   # the page's own origin: accepted
    assert _upgrade(s.port, here, f"http://evil.example:{s.port}") == 403
    assert _upgrade(s.port, here, "http://127.0.0.1:1") == 403  # another local page
    assert _upgrade(s.port, f"evil.example:{s.port}", own) == 403


def test_page_carries_a_strict_content_security_policy(c1_session):
    """Scripts and connections only from the page's own server (the browser tests play whole trials
    under this policy); no framing, no inline or eval'd script."""
    c = http.client.HTTPConnection("127.0.0.1", c1_session.port, timeout=30)
    c.request("GET", "/")
    policy = c.getresponse().getheader("Content-Security-Policy")
    c.close()
    rules = dict(r.strip().split(" ", 1) for r in policy.split(";"))
    assert rules["script-src"] == "'self'" and rules["connect-src"] == "'self'" and rules["default-src"] == "'self'"
    assert rules["frame-ancestors"] == "'none'"
    assert "unsafe" not in rules["script-src"]


@needs_browser
def test_c2_played_in_the_browser_saves_a_finished_row(chromium, tmp_path):
    s = Session(tmp_path, "C2")
    page, errors = _open(chromium, s)
    init = page.evaluate("hrcPlay.init()")
    assert init["condition"] == "C2" and not init["faces"] and init["autonomous"]
    # the page's projection and its raycast are inverse to each other on the hand's plane
    px, py = page.evaluate("hrcPlay.tableToScreen(0.7, 0.1)")
    np.testing.assert_allclose(page.evaluate(f"hrcPlay.screenToTable({px}, {py})"), [0.7, 0.1], atol=1e-6)
    _play(page)
    _submit(page, RATINGS)
    s.thread.join(timeout=30)
    assert s.rc == [0]
    r, log, rec = _check_row(s, "C2", RATINGS)
    assert math.isnan(r["T_min"])                 # C2 uses no trust constraint
    assert set(log["emotion"].fillna("")) == {""}  # no face in C2 (an empty cell reads as NaN)
    assert rec["timing"]["ticks"] == len(log)
    assert errors == []
    page.close()


@needs_browser
def test_c4_protective_stop_and_worried_face_in_the_browser(chromium, tmp_path):
    s = Session(tmp_path, "C4")
    page, errors = _open(chromium, s)
    init = page.evaluate("hrcPlay.init()")
    assert init["faces"] and init["condition"] == "C4"
    seen = _play(page, chase_gripper=True)
    assert seen is not None, "the protective stop never fired while the hand was under the gripper"
    st = seen["st"]
    # the stop fired because the tracked hand came within L_S of the gripper, and the face says so
    assert st["expression"] == "worried" and st["I_S"] <= DEFAULT.emotion.L_S
    assert np.linalg.norm(np.subtract(st["ee"], st["hand_est"])) <= DEFAULT.emotion.L_S + 1e-9
    assert seen["worried_face"] and seen["banner"]     # the screen's face is the worried one, the stop is shown
    assert st["stop_reason"] == "hand too close" and "too close" in seen["banner_text"]     # its reason, on the page
    done = page.evaluate("hrcPlay.done()")
    assert done["stop_counts"]["hand too close"] >= 1 and "protective stop" in page.inner_text("#summary")
    _submit(page, RATINGS)
    s.thread.join(timeout=30)
    assert s.rc == [0]
    r, log, rec = _check_row(s, "C4", RATINGS)
    assert r["T_min"] == DEFAULT.mpc.T_min
    # a stop for nearness (others may come from a motion-capture dropout: "tracking lost")
    near = [e for e in rec["events"] if e["kind"] == "safety_stop" and e["detail"].startswith("I_S = ")]
    assert near and r["safety_stops"] >= len(near)
    I_S = float(near[0]["detail"].split("=")[1].split()[0])
    assert I_S <= DEFAULT.emotion.L_S
    # in the log: while stopped the face is worried, the joints get no velocity, and the true
    # distance is within L_S plus the motion capture's error (2 mm jitter; the Kalman bridge)
    stopped = log[log["stop"]]
    assert len(stopped) > 0 and set(stopped["emotion"]) == {"worried"}
    assert stopped["qdot_norm"].max() < 1e-9
    first = log.index[np.isclose(log["t"], near[0]["t"])][0]
    assert log.loc[first, "stop"] and log.loc[first, "distance"] <= DEFAULT.emotion.L_S + 0.02
    assert errors == []
    page.close()


@needs_browser
def test_c1_mouse_wheel_is_the_wrist_wheel(chromium, c1_session):
    """C1: each wheel notch is one click of Baxter's wrist wheel (0.1 of v, from 0.7, at most 1), and
    the loop's v follows at its next decision; then the page is left without a row."""
    s = c1_session
    page, errors = _open(chromium, s)
    init = page.evaluate("hrcPlay.init()")
    assert not init["autonomous"] and init["wheel"] == pytest.approx(DEFAULT.human.wheel_start_mean)
    page.click("#start")
    _move(page, *init["ws"])
    for _ in range(4):                      # four notches up: 0.7 -> 1.0, the last one at the limit
        page.mouse.wheel(0, -100)
    _wait(page, "hrcPlay.state() && hrcPlay.state().v_cmd === 1", 60)
    for _ in range(2):                      # two down: 0.8
        page.mouse.wheel(0, 100)
    _wait(page, "hrcPlay.state() && Math.abs(hrcPlay.state().v_cmd - 0.8) < 1e-9", 60)
    assert page.evaluate("hrcPlay.state().wheel") == pytest.approx(0.8)
    assert errors == []
    page.close()


@needs_browser
def test_the_page_draws_frames_and_inputs_take_effect_during_a_trial(chromium):
    """Issue 29's probe, functional parts only (its numbers go to make bench): during a C2 trial the page
    draws frames and applies the pose blocks, one per frame: 8 bytes of header, then a 4x4 float32 pose
    (64 bytes) for each moving thing, in init's pose_paths: the working (left) arm's 15 links that move
    with its joints (7 from the upper shoulder to the wrist, 4 on the hand: gripper base, accelerometer,
    camera, range sensor, and the 4 finger links), the hand, the two parts the robot brings (one console:
    an I-drive and a switch row) and the one face plate. Every mouse move made from rest and both clicks
    (grasp at the bin, place at the spot) take effect."""
    from hrc.book import probe

    res = probe.measure("C2", time_scale=2.0, max_s=240, chromium=chromium)
    assert res["finished"] and res["page_errors"] == []
    assert res["fps_trial"] > 0 and res["renders_per_s"] > 0
    paths = res["pose_paths"]
    links = [p.rsplit("/", 1)[1] for p in paths if p.startswith("/meshcat/hrc/robot/")]
    assert len(links) == 15 and all(n.startswith(("left_", "l_gripper_")) for n in links)
    assert paths[len(links):] == ["/meshcat/hrc/hand", "/meshcat/hrc/parts/i_drive_0", "/meshcat/hrc/parts/switch_row_0",
                                  "/meshcat/hrc/parts/face_plate_0"]
    poses = res["messages"]["poses"]
    assert poses["per_s"] > 0 and poses["mean_bytes"] == 8 + 64 * 19
    assert res["move_latency_ms"]["n"] >= 4 and res["move_latency_ms"]["no_effect"] == 0, res["probe_log"]
    assert res["click_latency_ms"]["n"] == 2 and res["click_latency_ms"]["no_effect"] == 0, res["probe_log"]


def _scaled(seconds: float) -> float:
    """A deadline that grows with the machine's load (issue 27: a 2-core runner at load 4-7 is slow, not
    hung), at most 4 times ``seconds`` so that a real hang still fails."""
    import os

    return seconds * min(4.0, max(1.0, os.getloadavg()[0] / (os.cpu_count() or 1)))


def _readline_within(stream, seconds: float) -> str:
    """The next line of ``stream`` (a pipe), or '' when none comes within the scaled deadline."""
    got = []
    reader = threading.Thread(target=lambda: got.append(stream.readline()), daemon=True)
    reader.start()
    reader.join(_scaled(seconds))
    return got[0] if got else ""


@pytest.mark.parametrize("sig, code, word, via_main", [("SIGINT", 130, "Ctrl-C", False), ("SIGTERM", 143, "SIGTERM", True)])
def test_ctrl_c_stops_cleanly(tmp_path, sig, code, word, via_main):
    """SIGINT (or SIGTERM, through ``python -m hrc``) to a waiting ``hrc play``: exit code 128 + the signal,
    one line on stderr, no row, the port freed. The waits poll with deadlines that scale with the load."""
    import os
    import signal
    import socket
    import subprocess
    import sys

    port = _free_port()
    code_ = ("import argparse, sys; from hrc import play; ap = argparse.ArgumentParser(); "
             "play.add_parser(ap.add_subparsers()); a = ap.parse_args(sys.argv[1:]); sys.exit(a.func(a))")
    (tmp_path / "params.json").write_text(json.dumps(PARAMS))
    head = [sys.executable, "-m", "hrc"] if via_main else [sys.executable, "-c", code_]
    proc = subprocess.Popen([*head, "play", "--condition", "C3", "--out", str(tmp_path / "out"),
                             "--params", str(tmp_path / "params.json"), "--port", str(port)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=Path(__file__).parents[1])
    try:
        line = _readline_within(proc.stdout, 120)            # the URL: it is listening
        assert f"http://127.0.0.1:{port}/" in line, f"no URL within {_scaled(120):.0f} s: {line!r}"
        os.kill(proc.pid, getattr(signal, sig))
        out, err = proc.communicate(timeout=_scaled(60))
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == code, err
    assert err.strip().splitlines() == [f"stopped ({word}): no row written"]
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").glob("*.csv"))
    with socket.socket() as sock:                 # the port is free again
        sock.bind(("127.0.0.1", port))
