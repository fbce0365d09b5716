"""How smooth ``hrc play`` is for the player: one trial played by a script in headless Chromium, measured.

:func:`measure` starts ``hrc play`` (its CLI, in a thread), opens the page in Debian's Chromium through
playwright (software WebGL, as :mod:`hrc.book.browser` runs it), plays one short trial as the browser
tests do (grab at the bin, place at the worker's spot, hold there) and records, on the page:

* the animation frames (``requestAnimationFrame``) and the frames meshcat drew (``hrcPlay.renders``),
  before Start and during the trial;
* input latency: from an input event's own time stamp (when the browser got it) to the first animation
  frame that shows its effect, for a mouse move with the hand at rest (the hand starts toward the new
  point: it moved more than 2 mm in the state the page holds) and for a click at the bin or the spot with
  the hand there (the phase changes);
* the websocket's messages per type (count per second, bytes) and what the page sends;

and, from the server, the loop's slack per 10 ms tick (the share of late ticks); and the CPU seconds per
second of trial of this Python process (the loop, the server, playwright's client) and of the browser's
processes (per frame drawn too), which do not grow with the machine's load as wall times do. The numbers depend on
the machine and its load (both are in the result); ``make bench`` reports them
(``tests/benchmarks/bench_play_page.py``), the test suite asserts only that frames are drawn and that
inputs take effect. ``python -m hrc.book.probe C3`` prints one measurement as JSON.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import tempfile
import threading
import time
from pathlib import Path

__all__ = ["PAGE_PROBE", "measure", "summary"]

PAGE_PROBE = r"""
(() => {
  const M = window.__probe = {raf: [], msgs: [], sent: [], inputs: [], seen: []};
  let last = null;
  function tick(t) {                     // requested before the viewer's: runs first in every frame
    M.raf.push(t);
    const hp = window.hrcPlay;
    const st = hp && hp.state ? hp.state() : null;
    if (st && st !== last) { last = st; M.seen.push([t, st.t, st.hand[0], st.hand[1], st.phase]); }
    requestAnimationFrame(tick);
  }
  requestAnimationFrame(tick);
  const WS = window.WebSocket;
  function Probed(url, protocols) {
    const ws = protocols === undefined ? new WS(url) : new WS(url, protocols);
    ws.addEventListener('message', (ev) => {
      const t = performance.now();
      if (typeof ev.data === 'string') {
        const m = /"type": "(\w+)"/.exec(ev.data);
        M.msgs.push([t, m ? m[1] : '?', ev.data.length]);
      } else {
        const pose = ev.data.byteLength >= 4 && new DataView(ev.data).getUint32(0) === 0x48524350;
        M.msgs.push([t, pose ? 'poses' : 'commands', ev.data.byteLength]);
      }
    });
    const send = ws.send.bind(ws);
    ws.send = (d) => { M.sent.push([performance.now(), d.length]); send(d); };
    return ws;
  }
  Probed.prototype = WS.prototype;
  for (const k of ['CONNECTING', 'OPEN', 'CLOSING', 'CLOSED']) Probed[k] = WS[k];
  window.WebSocket = Probed;
  for (const kind of ['mousemove', 'click'])
    window.addEventListener(kind, (e) => M.inputs.push([kind, e.timeStamp, performance.now()]), true);
})();
"""
"""Added to the page before its own scripts (playwright's init script, outside the page's CSP): counts
frames and messages, keeps every new state the page holds with the frame that first had it, and the
time stamps of mouse inputs."""

MOVED_M = 0.002
"""A move took effect when the hand in the page's state is this far (m) from where it rested."""


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start(tmp: Path, condition: str, n_p: int, assembly_time: float, time_scale: float):
    from ..play import server

    (tmp / "params.json").write_text(json.dumps({"task": {"N_p": n_p}}))
    ap = argparse.ArgumentParser()
    server.add_parser(ap.add_subparsers())
    args = ap.parse_args(["play", "--condition", condition, "--out", str(tmp / "out"), "--name", "probe",
                          "--params", str(tmp / "params.json"), "--assembly-time", str(assembly_time),
                          "--time-scale", str(time_scale), "--port", str(_free_port())])
    games, rc = [], []
    thread = threading.Thread(target=lambda: rc.append(server.cmd_play(args, on_ready=games.append)), daemon=True)
    thread.start()
    t_end = time.monotonic() + 300
    while not games:
        if not thread.is_alive() or time.monotonic() > t_end:
            raise RuntimeError(f"hrc play did not start (exit {rc})")
        time.sleep(0.1)
    return games[0], thread


class _Player:
    """The scripted worker on one page: moves, clicks and the probes of their latency."""

    def __init__(self, page):
        self.page, self.probes = page, []

    def state(self):
        return self.page.evaluate("hrcPlay.state()")

    def move(self, x, y):
        px, py = self.page.evaluate(f"hrcPlay.tableToScreen({x}, {y})")
        self.page.mouse.move(px, py)
        return px, py

    def _last_input(self, kind):
        return self.page.evaluate(f"(() => {{ const a = __probe.inputs.filter(i => i[0] === '{kind}'); "
                                  "return a[a.length - 1]; })()")

    def rest_at(self, x, y, timeout=20.0):
        """The state once the hand is within 2 cm of (x, y) (a pixel is ~5 mm there) and did not move between two states."""
        t_end, prev = time.monotonic() + timeout, None
        while time.monotonic() < t_end:
            s = self.state()
            if s and math.hypot(s["hand"][0] - x, s["hand"][1] - y) < 0.02:
                if prev is not None and prev["t"] != s["t"] and prev["hand"] == s["hand"]:
                    return s
                prev = s
            time.sleep(0.03)
        return None

    def probe_move(self, x, y):
        self.move(x, y)
        inp = self._last_input("mousemove")
        self.probes.append(("move", inp[1], inp[2], None))

    def probe_click(self, x, y):
        """A click with the hand at rest at (x, y): its effect is the phase's change (a grasp, or a place
        followed at once by assembling when the parts are there)."""
        phase_before = self.state()["phase"]
        self.page.mouse.click(*self.move(x, y))
        inp = self._last_input("click")
        self.probes.append(("click", inp[1], inp[2], phase_before))
        t_end = time.monotonic() + 10
        while self.state()["phase"] == phase_before and time.monotonic() < t_end:
            time.sleep(0.02)

    def play(self, init, max_s):
        """Play until the form shows (or ``max_s`` wall seconds): probes at rest at the bin and the spot."""
        (bx, by), (wx, wy) = init["bin"], init["ws"]
        t_end = time.monotonic() + max_s
        while self.page.evaluate("hrcPlay.status()") != "form" and time.monotonic() < t_end:
            s = self.state()
            if s is None:
                time.sleep(0.05)
                continue
            if s["phase"] == "reach_out":
                self.move(bx, by)
                if self.rest_at(bx, by):
                    for d in (0.03, -0.03):          # a probe only from rest: its effect is the hand starting
                        if self.rest_at(bx, by):
                            self.probe_move(bx, by + d)
                        if self.rest_at(bx, by + d):
                            self.probe_move(bx, by)
                    if self.rest_at(bx, by):
                        self.probe_click(bx, by)
            elif s["phase"] == "reach_back":
                self.move(wx, wy)
                if self.rest_at(wx, wy):
                    self.probe_click(wx, wy)
            elif s["phase"] == "done":                     # the hand model is not stepped any more
                time.sleep(0.1)
            elif self.rest_at(wx, wy, timeout=3):          # waiting or assembling: small moves inside the ring
                self.probe_move(wx + 0.03, wy)
                if self.rest_at(wx + 0.03, wy, timeout=3):
                    self.probe_move(wx, wy)
            else:
                self.move(wx, wy)
                time.sleep(0.05)


def _cpu_s() -> tuple[float, float]:
    """CPU seconds so far (user + system) of this process and of its descendants (playwright's driver and
    Chromium's processes): what the work costs, whatever the machine's load does to its wall time."""
    import psutil

    me = psutil.Process()
    own = sum(me.cpu_times()[:2])
    kids = 0.0
    for c in me.children(recursive=True):
        try:
            kids += sum(c.cpu_times()[:2])
        except psutil.Error:
            pass
    return own, kids


def _latencies(probes, seen) -> dict:
    out = {"move": [], "click": [], "log": []}
    for kind, stamp, handled, phase in probes:
        before = [s for s in seen if s[0] < handled]
        after = [s for s in seen if s[0] >= stamp]
        if not after or after[-1][0] < handled + 500:     # the trial ended right after it: not judged
            continue
        if kind == "move":
            if not before:
                continue
            h0 = before[-1]
            hit = next((s for s in after if math.hypot(s[2] - h0[2], s[3] - h0[3]) > MOVED_M), None)
        else:
            hit = next((s for s in after if s[4] != phase), None)
        out[kind].append(math.inf if hit is None else hit[0] - stamp)     # inf: states came, none showed it
        out["log"].append([kind, round(stamp), round(handled), out[kind][-1], phase or
                           [round(v, 4) for v in h0[1:4]], None if hit is None else [round(v, 4) for v in hit[1:4]]])
    return out


def _stats(values) -> dict:
    import numpy as np

    v = np.asarray(values, float)
    if v.size == 0:
        return {"n": 0}
    fin = v[np.isfinite(v)]
    return {"n": int(v.size), "no_effect": int(v.size - fin.size),
            "median": float(np.median(fin)) if fin.size else math.nan,
            "p95": float(np.percentile(fin, 95)) if fin.size else math.nan, "max": float(v.max())}


def measure(condition: str = "C3", n_p: int = 1, assembly_time: float = 4.0, time_scale: float = 1.0,
            viewport: tuple[int, int] = (960, 640), max_s: float = 180.0, chromium=None) -> dict:
    """Play one ``condition`` trial in headless Chromium and return what the page and the loop did (see the
    module's text); ``n_p`` consoles, ``assembly_time`` s of holding each, the clock ``time_scale`` times
    real time, at most ``max_s`` wall seconds of play. ``chromium``: a playwright ``Browser`` to open the
    page in (a test's, whose sync playwright is already running in this thread), else one is launched."""
    from .. import _checks
    from ..conditions import CONDITIONS

    _checks.choice(condition, "condition", CONDITIONS)
    n_p = _checks.integer(n_p, "n_p", 1)
    _checks.positive(assembly_time, "assembly_time", "s")
    _checks.positive(time_scale, "time_scale")
    _checks.positive(max_s, "max_s", "s")
    if (not isinstance(viewport, (tuple, list)) or len(viewport) != 2
            or not all(isinstance(v, int) and not isinstance(v, bool) and v > 0 for v in viewport)):
        raise ValueError(f"viewport = {_checks.short(viewport)} is invalid: must be (width, height), two positive "
                         "integers (pixels)")

    import numpy as np
    from playwright.sync_api import sync_playwright

    from . import browser

    if not browser.available():
        raise FileNotFoundError(f"{browser.CHROMIUM} not found: apt-get install chromium (or `make chromium`)")
    load0 = os.getloadavg()
    t0 = time.monotonic()
    game, thread = _start(Path(tempfile.mkdtemp(prefix="hrc-probe-")), condition, n_p, assembly_time, time_scale)
    build_s = time.monotonic() - t0
    flags = [f for f in browser.FLAGS if f != "--headless"]
    pw = None
    try:
        if chromium is None:
            pw = sync_playwright().start()
            b = pw.chromium.launch(executable_path=browser.CHROMIUM, args=flags, headless=True)
        else:
            b = chromium
        page = b.new_page(viewport={"width": viewport[0], "height": viewport[1]})
        errors = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.add_init_script(PAGE_PROBE)
        page.goto(game.url)
        t_end = time.monotonic() + 120
        while not page.evaluate("window.hrcPlay && hrcPlay.ready()"):
            if time.monotonic() > t_end:
                raise RuntimeError("the page did not get its scene within 120 s")
            time.sleep(0.1)
        t_ready = time.monotonic()
        count = "(() => { const t = performance.now(); return [__probe.raf.filter(x => x > t - 1000).length, t]; })()"
        while page.evaluate(count)[0] < 20 and time.monotonic() - t_ready < 60:   # the first scene is being built
            time.sleep(0.5)
        settle_s = time.monotonic() - t_ready
        n0, r0 = page.evaluate("[__probe.raf.length, performance.now()]"), page.evaluate("hrcPlay.renders()")
        time.sleep(2.0)
        n1, r1 = page.evaluate("[__probe.raf.length, performance.now()]"), page.evaluate("hrcPlay.renders()")
        fps_before = (n1[0] - n0[0]) / ((n1[1] - n0[1]) / 1000)
        init = page.evaluate("hrcPlay.init()")
        page.click("#start")
        t_start, renders0 = page.evaluate("performance.now()"), page.evaluate("hrcPlay.renders()")
        cpu0 = _cpu_s()
        player = _Player(page)
        player.play(init, max_s)
        t_stop, renders1 = page.evaluate("performance.now()"), page.evaluate("hrcPlay.renders()")
        cpu1 = _cpu_s()
        data = page.evaluate("__probe")
        status = page.evaluate("hrcPlay.status()")
        ratio, software = page.evaluate("[hrcPlay.pixelRatio(), hrcPlay.software()]")
        page.close()
        if pw is not None:
            b.close()
    finally:
        if pw is not None:
            pw.stop()                    # closes the browser it launched
        slack = game.paced.slack_summary if game.paced is not None else None
        game.close()
        thread.join(timeout=30)
    dur = (t_stop - t_start) / 1000
    raf = np.array([t for t in data["raf"] if t_start <= t <= t_stop])
    iv = np.diff(raf) if raf.size > 1 else np.array([math.nan])
    msgs: dict = {}
    for t, kind, size in data["msgs"]:
        if t_start <= t <= t_stop:
            m = msgs.setdefault(kind, {"n": 0, "bytes": 0})
            m["n"] += 1
            m["bytes"] += size
    lat = _latencies(player.probes, data["seen"])
    return {
        "condition": condition, "n_p": n_p, "assembly_time_s": assembly_time, "time_scale": time_scale,
        "viewport": list(viewport), "cpus": os.cpu_count(), "load_before": [round(x, 2) for x in load0],
        "load_after": [round(x, 2) for x in os.getloadavg()], "build_s": build_s, "page_settle_s": settle_s,
        "finished": status == "form", "trial_wall_s": dur, "software_webgl": software, "pixel_ratio_end": ratio,
        "fps_before_start": fps_before, "renders_before_start_per_s": (r1 - r0) / 2.0,
        "fps_trial": raf.size / dur, "renders_per_s": (renders1 - renders0) / dur,
        "python_cpu_per_s": (cpu1[0] - cpu0[0]) / dur, "browser_cpu_per_s": (cpu1[1] - cpu0[1]) / dur,
        "browser_cpu_ms_per_drawn_frame": 1e3 * (cpu1[1] - cpu0[1]) / max(renders1 - renders0, 1),
        "frame_ms_median": float(np.median(iv)), "frame_ms_p95": float(np.percentile(iv, 95)),
        "move_latency_ms": _stats(lat["move"]), "click_latency_ms": _stats(lat["click"]),
        "messages": {k: {"per_s": v["n"] / dur, "mean_bytes": v["bytes"] / v["n"]} for k, v in sorted(msgs.items())},
        "page_sent_per_s": sum(1 for s in data["sent"] if t_start <= s[0] <= t_stop) / dur,
        "late_ticks": None if slack is None else slack["late_fraction"],
        "slack_median_ms": None if slack is None else slack["slack_median_ms"],
        "ticks": None if slack is None else slack["ticks"], "page_errors": errors, "pose_paths": init["pose_paths"],
        "probe_log": lat["log"],
    }


def summary(res: dict) -> str:
    """One line of a :func:`measure` result."""
    from .. import _checks

    keys = ("condition", "fps_trial", "renders_per_s", "fps_before_start", "move_latency_ms", "click_latency_ms",
            "late_ticks", "ticks", "load_before", "load_after", "cpus")
    if not isinstance(res, dict) or any(k not in res for k in keys):
        lacks = "" if not isinstance(res, dict) else f" (it lacks {', '.join(k for k in keys if k not in res)})"
        raise ValueError(f"res = {_checks.short(res, 80)} is invalid: must be a dict that measure() returned{lacks}")
    mv, ck = res["move_latency_ms"], res["click_latency_ms"]
    return (f"{res['condition']}: {res['fps_trial']:.1f} frames/s ({res['renders_per_s']:.1f} drawn) during the trial, "
            f"{res['fps_before_start']:.0f} before; move {mv.get('median', math.nan):.0f} ms median "
            f"(p95 {mv.get('p95', math.nan):.0f}, n {mv['n']}), click {ck.get('median', math.nan):.0f} ms "
            f"(n {ck['n']}); late ticks {100 * (res['late_ticks'] or 0):.1f} % of {res['ticks']}; "
            f"load {res['load_before'][0]:.1f} -> {res['load_after'][0]:.1f} on {res['cpus']} CPUs")


def main(argv=None) -> int:
    from .. import _checks
    from ..conditions import CONDITIONS

    if argv is not None and (not isinstance(argv, (list, tuple)) or not all(isinstance(a, str) for a in argv)):
        raise ValueError(f"argv = {_checks.short(argv, 80)} is invalid: must be a list of strings (the options) or None")

    ap = argparse.ArgumentParser(prog="python -m hrc.book.probe", description=__doc__.split("\n")[0])
    ap.add_argument("condition", choices=CONDITIONS)
    ap.add_argument("--max-s", type=float, default=180.0, help="wall seconds of play at most")
    ap.add_argument("--json", type=Path, default=None, help="also write the result here")
    a = ap.parse_args(argv)
    res = measure(a.condition, max_s=a.max_s)
    text = json.dumps(res, indent=1, default=float)
    print(text)
    print(summary(res))
    if a.json is not None:
        a.json.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
