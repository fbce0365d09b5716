"""make lab: python -m hrc.book.lab starts JupyterLab on 127.0.0.1 (with --allow-root only as root),
prints the URL with its token, and serves the student edition (_build/lab/student), never chapters/;
the edition is brought up to date without overwriting a student's edited notebook."""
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

from hrc.book import lab

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize("uid", [0, 1000])
def test_command_allow_root_only_as_root(monkeypatch, uid):
    monkeypatch.setattr(os, "geteuid", lambda: uid)
    cmd = lab.command(8888, open_browser=False)
    assert ("--allow-root" in cmd) == (uid == 0)
    assert "--ip=127.0.0.1" in cmd and not any(a.startswith("--ip=") and a != "--ip=127.0.0.1" for a in cmd)
    assert "--port=8888" in cmd and "--port-retries=0" in cmd and "--no-browser" in cmd
    assert f"--notebook-dir={ROOT / '_build' / 'lab' / 'student'}" in cmd      # the student edition, not chapters/
    assert not any("token" in a.lower() for a in cmd)        # the token goes in the environment


def _get(url: str):
    with urllib.request.urlopen(url, timeout=10) as resp:
        return resp.status, json.loads(resp.read())


def test_lab_serves_the_student_edition(tmp_path):
    """Start the server as make lab does, on a free port; read the printed URL; list /api/contents:
    every chapter, in its student edition, in _build/lab/student."""
    port = lab.free_port()
    env = dict(os.environ, JUPYTER_RUNTIME_DIR=str(tmp_path / "runtime"), JUPYTER_CONFIG_DIR=str(tmp_path / "cfg"),
               JUPYTERLAB_WORKSPACES_DIR=str(tmp_path / "ws"), PYTHONUNBUFFERED="1")
    env.pop("JUPYTER_TOKEN", None)
    proc = subprocess.Popen([sys.executable, "-m", "hrc.book.lab", "--port", str(port), "--no-browser"], cwd=ROOT, env=env,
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
        assert any("the student edition in" in line for line in log)
        status, nb = _get(f"http://127.0.0.1:{port}/api/contents/04_progress_and_phri_mpc.ipynb?token={token}")
        assert status == 200 and nb["path"] == "04_progress_and_phri_mpc.ipynb"
        assert nb["content"]["metadata"]["hrc_edition"] == "student"
        assert (ROOT / "_build" / "lab" / "student" / "04_progress_and_phri_mpc.ipynb").is_file()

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


def _edition(tmp_path, edition="student"):
    from hrc.book import booktools

    src = tmp_path / "chapters"
    src.mkdir(exist_ok=True)
    for name in ("03_joint_velocity_control.ipynb", "04_progress_and_phri_mpc.ipynb"):
        if not (src / name).exists():
            (src / name).write_bytes((ROOT / "chapters" / name).read_bytes())
    return src, booktools.lab_edition(edition, tmp_path / "lab" / edition, chapters=src, quiet=True)


def _age(path, seconds):
    t = path.stat().st_mtime - seconds
    os.utime(path, (t, t))


def test_a_stale_notebook_is_rewritten_and_an_edited_one_kept(tmp_path):
    """Missing: written. Older than its chapter and untouched: rewritten. Edited by the student and
    its chapter changed: the student's file is kept and the new one written beside it."""
    import nbformat

    src, out = _edition(tmp_path)
    mine, other = out / "03_joint_velocity_control.ipynb", out / "04_progress_and_phri_mpc.ipynb"
    assert mine.is_file() and other.is_file()
    nb = nbformat.read(mine, as_version=4)
    nb.cells.append(nbformat.v4.new_code_cell("my_answer = 42"))
    nb.metadata["kernelspec"]["display_name"] = "autosaved"           # metadata alone is no edit
    nbformat.write(nb, mine)
    for path in (src / mine.name, src / other.name):                # the chapters change
        chapter = nbformat.read(path, as_version=4)
        chapter.cells.append(nbformat.v4.new_markdown_cell("A new closing remark of the chapter."))
        nbformat.write(chapter, path)
    for path in (mine, other):
        _age(path, 3600)
    _edition(tmp_path)
    assert "my_answer = 42" in mine.read_text()                     # kept
    updated = out / "03_joint_velocity_control.updated.ipynb"
    assert "A new closing remark" in updated.read_text() and "my_answer" not in updated.read_text()
    assert "A new closing remark" in other.read_text()              # untouched: rewritten
    assert not (out / "04_progress_and_phri_mpc.updated.ipynb").exists()


def test_the_instructor_edition_is_a_plain_copy_with_its_solutions(tmp_path):
    import nbformat

    _, out = _edition(tmp_path, "instructor")
    nb = nbformat.read(out / "04_progress_and_phri_mpc.ipynb", as_version=4)
    assert nb.cells[0].source.startswith("> **Instructor edition.**")
    text = "\n".join(c.source for c in nb.cells if c.cell_type == "markdown")
    assert "#### Solution to Exercise 4.1 (instructor edition)" in text and ":::" not in text


def test_the_lab_never_serves_the_chapters_folder():
    from hrc.book import booktools

    with pytest.raises(ValueError, match="out_dir"):
        booktools.lab_edition("student", ROOT / "chapters")
    with pytest.raises(ValueError, match="edition"):
        booktools.lab_edition("teacher")
