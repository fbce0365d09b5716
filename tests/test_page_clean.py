"""The page-cleanliness rule: no executed output shows a warning, a traceback or an absolute path of
the machine that built it (``hrc.book.booktools``; ``make book`` runs the same check on the built HTML).

The scanners are tested on small synthetic pages and notebooks; then the chapters that used to break
the rule (01: a raw spec repr, 08: an IPython warning, 11: do-mpc and CasADi warnings) are executed
in a fresh kernel and their outputs scanned. That execution is also their run top to bottom in
``make test``: its nbmake leaves these chapters out (the Makefile's NBMAKE_ELSEWHERE) rather than
execute them twice.
"""
import re
from pathlib import Path

import nbformat
import pytest

from hrc.book import booktools

CHAPTERS = Path(__file__).resolve().parents[1] / "chapters"

_PAGE = """<html><body>
<p>Chapter text may say Warning, Traceback or /work/main: it is not output.</p>
<div class="cell docutils container">
<div class="cell_input docutils container"><pre>warnings.warn("careful")  # /root/x in the source is fine</pre></div>
<div class="cell_output docutils container">
<div class="output stream highlight-myst-ansi notranslate"><div class="highlight"><pre>hello</pre></div></div>
<div class="output stderr highlight-myst-ansi notranslate"><div class="highlight"><pre>/tmp/ipykernel_1/2.py:3: UserWarning: careful
  warnings.warn("careful")</pre></div></div>
</div></div>
<div class="cell docutils container"><div class="cell_output docutils container">
<div class="output traceback highlight-ipythontb notranslate"><pre>Traceback (most recent call last)</pre></div>
</div></div>
<div class="cell docutils container"><div class="cell_output docutils container">
<div class="output text_html"><div><iframe srcdoc="WARNING: three.js /root/x"></iframe>
<script>console.warn("WARNING: Multiple instances")</script><table><tr><td>0.25</td></tr></table></div></div>
</div></div>
<div class="cell docutils container"><div class="cell_output docutils container">
<div class="output text_plain"><pre>loaded /home/user/.venv/lib/python3.11/site-packages/x.py</pre></div>
</div></div>
<p>https://example.org/work/page is a link in the text, not output.</p>
</body></html>"""


def test_page_scanner_finds_only_what_outputs_show(tmp_path):
    (tmp_path / "index.html").write_text(_PAGE)
    found = booktools.page_output_problems(tmp_path)
    kinds = sorted(k for _, k, _ in found)
    # stderr cell: the warning and the /tmp/ path; traceback cell; text cell: /home/ and /site-packages/
    assert kinds == ["absolute path", "absolute path", "absolute path", "traceback", "warning"], found
    assert all(f == "index.html" for f, _, _ in found)
    assert not any("three.js" in e or "Multiple instances" in e for _, _, e in found)   # script / attribute
    with pytest.raises(SystemExit, match="5 problems in executed outputs"):
        booktools.check(tmp_path)


def test_a_clean_page_passes(tmp_path, capsys):
    clean = _PAGE.split('<div class="cell docutils container">')[0] + "</body></html>"
    (tmp_path / "index.html").write_text(clean.replace("<html><body>", "<html><body>\n"))
    assert booktools.page_output_problems(tmp_path) == []
    booktools.check(tmp_path)
    assert "no warnings, tracebacks or absolute paths" in capsys.readouterr().out


def test_patterns_by_hand():
    t = booktools.text_problems
    assert [k for k, _ in t("x.py:3: FutureWarning: soon")] == ["warning"]
    assert [k for k, _ in t("[IPKernelApp] WARNING | over TCP")] == ["warning"]
    assert t("the robot is worried; warnings are filtered") == []            # lower case is prose
    assert t("https://docs.org/work/x and ./tmp/y and ~/tmp/z") == []       # not absolute paths
    assert [k for k, _ in t("saved to /tmp/out.html")] == ["absolute path"]
    assert [k for k, _ in t("/usr/lib/python3/dist-packages/a.py")] == ["absolute path"]


def test_notebook_scanner(tmp_path):
    nb = nbformat.v4.new_notebook()
    ok = nbformat.v4.new_code_cell("print(1)", outputs=[nbformat.v4.new_output("stream", name="stdout", text="1\n")])
    warn = nbformat.v4.new_code_cell("w()", outputs=[nbformat.v4.new_output(
        "stream", name="stderr", text="/work/main/.venv/lib/python3.11/site-packages/a.py:1: UserWarning: x\n")])
    err = nbformat.v4.new_code_cell("1/0", outputs=[nbformat.v4.new_output(
        "error", ename="ZeroDivisionError", evalue="division by zero", traceback=[])])
    html = nbformat.v4.new_code_cell("HTML()", outputs=[nbformat.v4.new_output(
        "display_data", data={"text/html": '<div><iframe srcdoc="WARNING /root/"></iframe><script>WARNING</script>'
                                           "<b>fine</b></div>", "text/plain": "<HTML object>"})])
    nb.cells = [nbformat.v4.new_markdown_cell("Warning in prose, /work/ too"), ok, warn, err, html]
    found = booktools.notebook_output_problems(nb)
    assert sorted((i, k) for i, k, _ in found) == [(2, "absolute path"), (2, "absolute path"), (2, "warning"),
                                                   (3, "traceback")]


EXECUTED = ["01_hybrid_cell", "08_emotion_and_transparency", "11_performance"]
"""The chapters executed here (and so left out of ``make test``'s nbmake)."""


def test_make_test_leaves_to_this_test_only_the_chapters_it_executes():
    """Every chapter runs in ``make test``: nbmake skips exactly the chapters this file executes."""
    text = (CHAPTERS.parent / "Makefile").read_text()
    listed = re.search(r"^NBMAKE_ELSEWHERE\s*:=(.*)$", text, re.M)
    assert listed, "the Makefile defines NBMAKE_ELSEWHERE"
    assert listed.group(1).split() == [f"chapters/{name}.ipynb" for name in EXECUTED]
    assert all((CHAPTERS / f"{name}.ipynb").is_file() for name in EXECUTED)
    recipe = text.split("\ntest:", 1)[1].split("\n\n", 1)[0]
    assert "--nbmake chapters" in recipe and "$(addprefix --ignore=,$(NBMAKE_ELSEWHERE))" in recipe


@pytest.mark.parametrize("name", EXECUTED)
def test_chapter_outputs_are_clean(name):
    from nbclient import NotebookClient

    nb = nbformat.read(CHAPTERS / f"{name}.ipynb", as_version=4)
    NotebookClient(nb, timeout=600, kernel_name="python3",
                   resources={"metadata": {"path": str(CHAPTERS)}}).execute()
    found = booktools.notebook_output_problems(nb)
    assert not found, "\n".join(f"cell {i}: {k}: {e}" for i, k, e in found)
    # no raw repr of a tab-separated string (chapter 01 used to print dm_env's action spec so)
    streams = [o["text"] for c in nb.cells if c.cell_type == "code" for o in c.outputs if o.output_type == "stream"]
    assert not any("\\t" in t for t in streams)
