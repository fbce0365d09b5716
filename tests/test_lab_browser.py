"""What a student sees in JupyterLab: a real browser (playwright driving the project's Chromium,
``make chromium``) on the lab that ``hrc.book.lab`` serves, with no JupyterLab extension.

Chapter 04 in its student edition (``hrc.book.booktools``' plain Jupyter markdown): an exercise heading
carries its book number (Exercise 4.1), the paper's eq. (15) is rendered by MathJax with the tag
15, no MyST syntax shows (``:::``, ``(eq-``), and no sentence of a solution is on the page. The
instructor edition of the same chapter shows a solution under its heading.

Robust on a loaded 2-core machine: every wait polls with a generous deadline; nothing is timed.
"""
from __future__ import annotations

import os
import queue
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import nbformat
import pytest

from hrc.book import booktools, browser, lab

ROOT = Path(__file__).resolve().parents[1]
CHAPTER = ROOT / "chapters" / "04_progress_and_phri_mpc.ipynb"
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]
"""The machine probe's flags; the profile is a fresh folder (``--user-data-dir``, given by playwright)."""

pytestmark = pytest.mark.skipif(not browser.available(),
                                reason=f"{browser.CHROMIUM} is missing: `make chromium` installs it (make test does)")


class _Lab:
    """``python -m hrc.book.lab --notebook-dir DIR`` in its own process group, its URL read from its output."""

    def __init__(self, folder: Path, tmp: Path):
        self.port = lab.free_port()
        env = dict(os.environ, JUPYTER_RUNTIME_DIR=str(tmp / "runtime"), JUPYTER_CONFIG_DIR=str(tmp / "cfg"),
                   JUPYTERLAB_WORKSPACES_DIR=str(tmp / "ws"), JUPYTER_DATA_DIR=str(tmp / "data"),
                   PYTHONUNBUFFERED="1")
        env.pop("JUPYTER_TOKEN", None)
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "hrc.book.lab", "--port", str(self.port), "--no-browser", "--notebook-dir", str(folder)],
            cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
        lines: queue.Queue = queue.Queue()
        threading.Thread(target=lambda: [lines.put(line) for line in self.proc.stdout], daemon=True).start()
        pattern = re.compile(rf"^\s+http://127\.0\.0\.1:{self.port}/lab\?token=(\w+)\s*$")
        log, found, deadline = [], None, time.monotonic() + 300
        while found is None and time.monotonic() < deadline and self.proc.poll() is None:
            try:
                line = lines.get(timeout=1)
            except queue.Empty:
                continue
            log.append(line)
            found = pattern.match(line)
        if not found:
            self.close()
            pytest.fail(f"hrc.book.lab printed no URL (exit {self.proc.poll()}):\n" + "".join(log[-40:]))
        self.token = found.group(1)

    def url(self, notebook: str, workspace: str) -> str:
        """The notebook opened in a workspace of its own (no tab of another test restored beside it)."""
        return f"http://127.0.0.1:{self.port}/lab/workspaces/{workspace}/tree/{notebook}?token={self.token}"

    def close(self):
        for sig, wait in ((signal.SIGTERM, 30), (signal.SIGKILL, 10)):
            try:
                os.killpg(self.proc.pid, sig)
            except ProcessLookupError:
                break
            try:
                self.proc.wait(wait)
                break
            except subprocess.TimeoutExpired:
                continue


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    """Chapter 04 in both editions, written as make lab writes them, and one lab serving both."""
    tmp = tmp_path_factory.mktemp("lab_browser")
    src = tmp / "chapters"
    src.mkdir()
    shutil.copy(CHAPTER, src / CHAPTER.name)
    booktools.lab_edition("student", tmp / "serve" / "student", chapters=src, quiet=True)
    booktools.lab_edition("instructor", tmp / "serve" / "instructor", chapters=src, quiet=True)
    server = _Lab(tmp / "serve", tmp)
    yield server
    server.close()


@pytest.fixture(scope="module")
def page(served, tmp_path_factory):
    from playwright.sync_api import sync_playwright

    profile = tmp_path_factory.mktemp("chromium_profile")
    with sync_playwright() as p:
        context = p.chromium.launch_persistent_context(str(profile), executable_path=browser.CHROMIUM,
                                                       args=FLAGS, headless=True,
                                                       viewport={"width": 1280, "height": 900})
        try:
            yield context.new_page()
        finally:
            context.close()


def _poll(page, expression: str, timeout: float = 240.0):
    """The value of ``expression`` in the page once it is truthy; fails after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while True:
        value = page.evaluate(expression)
        if value:
            return value
        assert time.monotonic() < deadline, f"not true within {timeout} s: {expression}"
        time.sleep(0.5)


NOTEBOOK = "document.querySelector('.jp-NotebookPanel:not(.lm-mod-hidden) .jp-Notebook')"
"""The notebook on screen (JupyterLab keeps other open tabs in the page, hidden)."""

RENDERED = """(() => {
  const nb = %s;
  if (!nb) return null;
  const cells = [...nb.querySelectorAll('.jp-MarkdownCell')];
  const md = [...nb.querySelectorAll('.jp-MarkdownCell .jp-RenderedMarkdown')];
  if (cells.some(c => !c.querySelector('.jp-RenderedMarkdown') && !c.classList.contains('jp-mod-editMode'))) return null;
  const math = [...nb.querySelectorAll('.jp-RenderedMarkdown mjx-container')];
  const pending = md.some(e => /\\$\\$/.test(e.innerText));
  if (md.length === 0 || pending) return null;
  return {
    text: md.map(e => e.innerText).join('\\n'),
    headings: [...nb.querySelectorAll('.jp-RenderedMarkdown h4')].map(e => e.innerText.trim()),
    labels: math.map(m => {
      const tag = m.querySelector('mjx-assistive-mml mlabeledtr > mtd');   // MathJax's MathML: the \\tag
      return m.querySelector('mjx-labels') && tag ? tag.textContent.trim() : '';
    }).filter(s => s),
  };
})()"""


SCROLLER = f"({NOTEBOOK}.querySelector('.jp-WindowedPanel-outer') || {NOTEBOOK})"


def _open(page, served, folder: str, n_markdown: int):
    """Open the notebook and scroll it to the end, so every markdown cell is rendered; the page's
    text, h4 headings and labelled equations, as the student sees them."""
    page.goto(served.url(f"{folder}/{CHAPTER.name}", folder), timeout=300_000)
    _poll(page, f"(() => {{ const n = {NOTEBOOK}; return n && n.querySelectorAll('.jp-Cell').length > 0; }})()")
    seen = {"text": "", "headings": [], "labels": []}
    for _ in range(400):                   # scroll cell by cell: a windowed notebook renders what is near the view
        page.evaluate(f"(() => {{ const n = {SCROLLER}; n.scrollBy(0, 400); }})()")
        time.sleep(0.5)
        got = _poll(page, RENDERED % NOTEBOOK, timeout=120.0)    # every cell in view rendered, its math typeset
        seen["text"] += "\n" + got.get("text", "")
        seen["headings"] += [h for h in got.get("headings", []) if h not in seen["headings"]]
        seen["labels"] += [s for s in got.get("labels", []) if s not in seen["labels"]]
        at_end = page.evaluate(f"(() => {{ const n = {SCROLLER}; "
                               "return n.scrollTop + n.clientHeight >= n.scrollHeight - 2; })()")
        if at_end and len(seen["headings"]) >= n_markdown:
            break
        if at_end:
            time.sleep(1.0)
    return seen


def _solution_sentences() -> list[str]:
    """Runs of at least six words of chapter 04's solution prose between its math and code (MathJax
    and code spans render differently from their source), reduced to words as ``booktools.leaks``
    compares them."""
    nb = nbformat.read(CHAPTER, as_version=4)
    out = []
    for i in booktools.solution_cells(nb, CHAPTER.name):
        cell = nb.cells[i]
        if cell.cell_type != "markdown":
            continue
        prose = "\n".join(line for line in cell.source.split("\n") if not line.lstrip().startswith(("```", ":")))
        for run in re.split(r"\$\$.*?\$\$|\$[^$]*\$|`[^`]*`|(?<=[.!?:;])\s+", prose, flags=re.S):
            words = booktools._words(run)
            if len(words.split()) >= 6:
                out.append(words)
    assert out, "chapter 04's solutions have no plain sentence to look for"
    return out


def _shown(sentences: list[str], text: str) -> list[str]:
    words = " " + booktools._words(text) + " "
    return [s for s in sentences if f" {s} " in words]


def _expected_exercises() -> list[str]:
    nb = nbformat.read(CHAPTER, as_version=4)
    return [f"Exercise {n}" for n in booktools.exercise_numbers(nb, 4).values()]


def test_the_student_sees_numbered_exercises_tagged_equations_and_no_solution(page, served):
    exercises = _expected_exercises()
    seen = _open(page, served, "student", len(exercises))
    text = seen["text"]
    numbered = [h for h in seen["headings"] if re.match(r"^Exercise 4\.\d+ — \S", h)]
    assert [h.split(" — ")[0] for h in numbered] == exercises, seen["headings"]
    assert "(15)" in seen["labels"], f"no equation tagged (15) among {seen['labels']}"
    for raw in (":::", "(eq-", "{solution", "{exercise}", ":label:", "Solution to Exercise"):
        assert raw not in text, f"{raw!r} is on the student's page"
    frags = booktools.solution_fragments(nbformat.read(CHAPTER, as_version=4), CHAPTER.name)
    assert booktools.leaks(frags, text) == []
    assert _shown(_solution_sentences(), text) == []


def test_the_instructor_edition_shows_the_solutions(page, served):
    exercises = _expected_exercises()
    seen = _open(page, served, "instructor", len(exercises))
    assert "Instructor edition." in seen["text"]
    solutions = [h for h in seen["headings"] if h.startswith("Solution to Exercise 4.")]
    assert solutions, seen["headings"]
    assert _shown(_solution_sentences(), seen["text"]), "no solution sentence on the instructor's page"
    assert ":::" not in seen["text"] and "(eq-" not in seen["text"]
