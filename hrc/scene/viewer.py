"""The meshcat plumbing of the cell scene: an offline recorder and its page, and a loopback-only server.

* :class:`OfflineWindow` stands in for meshcat's ``ViewerWindow``: it records every command (a later
  one on the same path replaces the earlier, like meshcat's server tree) and optionally forwards it
  to a live window. :meth:`OfflineWindow.html` writes the record as ONE self-contained HTML page:
  meshcat's bundled ``main.min.js`` inlined, the commands embedded as base64 msgpack and replayed
  synchronously, so book builds, tests and replays need no server.
* :class:`LocalServer` / :func:`start_server` run meshcat's ZMQ/websocket bridge in a subprocess
  with both sockets bound to 127.0.0.1 (meshcat's own ``meshcat-server`` binds its HTTP port on
  every interface); a free loopback port is picked when none is given.

:mod:`hrc.scene.cell_scene` draws the cell through these.
"""
from __future__ import annotations

import base64
import os
import re
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np

from .. import _checks


def hex_color(rgb) -> int:
    """A meshcat (three.js) colour integer ``0xRRGGBB`` from RGB(A) floats in [0, 1] (clipped)."""
    if np.ndim(rgb) != 1 or len(rgb) not in (3, 4):
        raise ValueError(f"rgb = {rgb!r} is invalid: must be 3 or 4 numbers in [0, 1] (red, green, blue[, alpha])")
    _checks.vector(rgb, len(rgb), "rgb", "3 or 4 finite numbers in [0, 1]")
    r, g, b = (int(round(255 * min(max(float(c), 0.0), 1.0))) for c in rgb[:3])
    return (r << 16) + (g << 8) + b


class OfflineWindow:
    """A stand-in for meshcat's ``ViewerWindow`` that records commands instead of sending them.

    Like meshcat's server tree, a later ``set_object``/``set_transform``/``set_property`` on the same
    path replaces the earlier one, so the export holds the final scene plus its animation.
    """

    def __init__(self, forward=None):
        if forward is not None and not callable(getattr(forward, "send", None)):
            raise ValueError(f"forward = {forward!r:.60} is invalid: must be None or a window with a send(command) method")
        self.commands: dict[tuple, bytes] = {}
        self.forward = forward

    def send(self, command):
        import umsgpack

        if not callable(getattr(command, "lower", None)):
            raise ValueError(f"command = {command!r:.60} is invalid: must be a meshcat command (with a lower() method)")
        data = command.lower()
        kind = data["type"]
        if kind == "delete":
            prefix = data["path"]
            self.commands = {k: v for k, v in self.commands.items() if not k[1].startswith(prefix)}
        else:
            key = (kind, data.get("path", ""), data.get("property", ""))
            self.commands.pop(key, None)  # re-insert at the end: order of last change
            self.commands[key] = umsgpack.packb(data)
        if self.forward is not None:
            self.forward.send(command)

    def close(self):
        pass

    def html(self, title: str = "hrc cell") -> str:
        """One self-contained HTML page: meshcat's viewer inlined, the commands replayed in order."""
        import meshcat

        if not isinstance(title, str):
            raise ValueError(f"title = {title!r} is invalid: must be a string")
        js = (Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js").read_text(encoding="utf-8")
        js = js.replace("</script", "<\\/script")
        order = {"set_object": 0, "set_property": 1, "set_transform": 1, "set_animation": 2}
        keys = sorted(self.commands, key=lambda k: order.get(k[0], 1))  # stable: keeps insertion order
        blobs = ",\n".join('"' + base64.b64encode(self.commands[k]).decode("ascii") + '"' for k in keys)
        return f"""<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title>
<style>body {{margin: 0;}} #meshcat-pane {{width: 100vw; height: 100vh; overflow: hidden;}}</style>
</head>
<body>
<div id="meshcat-pane"></div>
<script>
{js}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var hrcCommands = [
{blobs}
];
function hrcDecode(s) {{ var b = atob(s); var a = new Uint8Array(b.length);
  for (var i = 0; i < b.length; i++) a[i] = b.charCodeAt(i); return a; }}
for (var i = 0; i < hrcCommands.length; i++) viewer.handle_command_bytearray(hrcDecode(hrcCommands[i]));
</script>
</body>
</html>
"""


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


_SERVE = r"""
import sys, tornado.web
_listen = tornado.web.Application.listen
def listen(self, port, address="127.0.0.1", **kw):
    return _listen(self, port, address="127.0.0.1", **kw)
tornado.web.Application.listen = listen
from meshcat.servers import zmqserver
sys.argv = ["meshcat-server", "--zmq-url", sys.argv[1]]
zmqserver.main()
"""


class LocalServer:
    """meshcat's ZMQ/websocket bridge in a subprocess, both of its sockets bound to 127.0.0.1.

    meshcat's own ``meshcat-server`` binds ZMQ to 127.0.0.1 but its HTTP/websocket port on every
    interface; here tornado's ``listen`` is pinned to 127.0.0.1. Use as a context manager or call
    :meth:`close` (kills only this process).
    """

    def __init__(self, zmq_port: int | None = None, timeout: float = 20.0):
        if zmq_port is not None:
            _checks.number(_checks.integer(zmq_port, "zmq_port"), "zmq_port", "must be an integer port in 1..65535",
                           lambda x: 1 <= x <= 65535)
        timeout = _checks.positive(timeout, "timeout", "s")
        self.zmq_url = f"tcp://127.0.0.1:{zmq_port or _free_port()}"
        self.proc = subprocess.Popen([sys.executable, "-u", "-c", _SERVE, self.zmq_url],
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
        self.web_url = None
        import select
        import time

        t_end = time.monotonic() + timeout
        buf = b""
        while self.web_url is None:
            if self.proc.poll() is not None:
                raise RuntimeError(f"meshcat server exited: {self.proc.stderr.read().decode(errors='replace')[-2000:]}")
            if time.monotonic() > t_end:
                self.close()
                raise RuntimeError("meshcat server did not start in time")
            r, _, _ = select.select([self.proc.stdout], [], [], 0.2)
            if r:
                buf += os.read(self.proc.stdout.fileno(), 4096)
                m = re.search(rb"web_url=(\S+)", buf)
                if m:
                    self.web_url = m.group(1).decode()

    def visualizer(self):
        import meshcat

        return meshcat.Visualizer(zmq_url=self.zmq_url)

    def close(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=10)
        for f in (self.proc.stdout, self.proc.stderr):
            if f:
                f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def start_server(zmq_port: int | None = None) -> LocalServer:
    """Start a meshcat server listening on 127.0.0.1 only; see :class:`LocalServer`."""
    return LocalServer(zmq_port)  # LocalServer checks zmq_port
