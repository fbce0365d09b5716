"""make lab: python -m hrc.lab starts JupyterLab on 127.0.0.1 (with --allow-root only as root),
prints the URL with its token, and serves the chapters."""
from __future__ import annotations

import json
import os
import queue
import re
import signal
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest

from hrc import lab

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize("uid", [0, 1000])
def test_command_allow_root_only_as_root(monkeypatch, uid):
    monkeypatch.setattr(os, "geteuid", lambda: uid)
    cmd = lab.command(8888, open_browser=False)
    assert ("--allow-root" in cmd) == (uid == 0)
    assert "--ip=127.0.0.1" in cmd and not any(a.startswith("--ip=") and a != "--ip=127.0.0.1" for a in cmd)
    assert "--port=8888" in cmd and "--port-retries=0" in cmd and "--no-browser" in cmd
    assert f"--notebook-dir={ROOT / 'chapters'}" in cmd
    assert not any("token" in a.lower() for a in cmd)        # the token goes in the environment


def _get(url: str):
    with urllib.request.urlopen(url, timeout=10) as resp:
        return resp.status, json.loads(resp.read())


def test_lab_serves_the_chapters(tmp_path):
    """Start the server as make lab does, on a free port; read the printed URL; list /api/contents."""
    port = lab.free_port()
    env = dict(os.environ, JUPYTER_RUNTIME_DIR=str(tmp_path / "runtime"), JUPYTER_CONFIG_DIR=str(tmp_path / "cfg"),
               JUPYTERLAB_WORKSPACES_DIR=str(tmp_path / "ws"), PYTHONUNBUFFERED="1")
    env.pop("JUPYTER_TOKEN", None)
    proc = subprocess.Popen([sys.executable, "-m", "hrc.lab", "--port", str(port), "--no-browser"], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    lines: queue.Queue = queue.Queue()
    threading.Thread(target=lambda: [lines.put(line) for line in proc.stdout], daemon=True).start()
    log, found = [], None
    try:
        deadline = time.monotonic() + 180
        pattern = re.compile(rf"^\s+(http://127\.0\.0\.1:{port}/lab\?token=(\w+))\s*$")
        while found is None and time.monotonic() < deadline and proc.poll() is None:
            try:
                line = lines.get(timeout=1)
            except queue.Empty:
                continue
            log.append(line)
            found = pattern.match(line)
        assert found, f"no URL with a token printed (exit {proc.poll()}):\n" + "".join(log[-40:])
        token = found.group(2)
        assert len(token) >= 32

        status, body = _get(f"http://127.0.0.1:{port}/api/contents?token={token}")
        assert status == 200
        names = {item["name"] for item in body["content"]}
        chapters = {p.name for p in (ROOT / "chapters").glob("*.ipynb")}
        assert "00_overview.ipynb" in names and chapters <= names

        with pytest.raises(urllib.error.HTTPError) as err:   # the token is required
            _get(f"http://127.0.0.1:{port}/api/contents")
        assert err.value.code == 403
    finally:
        try:
            os.killpg(proc.pid, signal.SIGTERM)     # the launcher and JupyterLab (one process group)
        except ProcessLookupError:
            pass
        try:
            proc.wait(20)
        except subprocess.TimeoutExpired:
            pass
        try:
            os.killpg(proc.pid, signal.SIGKILL)     # whatever is left of the group
        except ProcessLookupError:
            pass
        proc.wait()
    deadline = time.monotonic() + 10
    while not lab.port_is_free(port) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert lab.port_is_free(port), "the server still listens after being stopped"
