"""The book builds offline and its pages load nothing from the network.

A one-page book is built in a temporary folder with the project's own Sphinx configuration
(MathJax copied into the build), then every page is scanned for external scripts/stylesheets.
"""
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from hrc.book import booktools

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def one_page_book(tmp_path_factory):
    src = tmp_path_factory.mktemp("book_src")
    shutil.copy(ROOT / "hrc_book" / "conf.py", src / "conf.py")
    (src / "index.md").write_text("# A page with math\n\n$$ v = 1 $$ (eq-15)\n\n"
                                  "$$ \\dot q = J^*(q)\\,\\dot x $$ (eq-test)\n\nSee {eq}`eq-test`.\n")
    out = src / "_html"
    env = {"HRC_BOOK_EXECUTE": "off", "PATH": "/usr/bin:/bin"}
    proc = subprocess.run([sys.executable, "-m", "sphinx", "-b", "html", "-q", str(src), str(out)],
                          capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return out


def test_book_has_index_and_local_mathjax(one_page_book):
    html = (one_page_book / "index.html").read_text()
    assert "_static/mathjax/tex-chtml.js" in html
    assert (one_page_book / "_static" / "mathjax" / "tex-chtml.js").stat().st_size > 100_000
    assert 'class="math' in html


def test_equations_carry_the_papers_numbers(one_page_book):
    """``(eq-15)`` is shown as (15), the paper's number, though it is the page's first equation;
    a label that is not a paper number keeps Sphinx's count (2)."""
    html = (one_page_book / "index.html").read_text()
    assert '<span class="eqno">(15)' in html and '<span class="eqno">(2)' in html
    assert '<span class="eqno">(1)' not in html


def test_no_external_scripts_or_stylesheets(one_page_book):
    assert booktools.external_references(one_page_book) == []


def test_scanner_catches_a_cdn_script(tmp_path):
    (tmp_path / "index.html").write_text(
        '<script src="https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-chtml.js"></script>'
        '<link rel="stylesheet" href="//fonts.googleapis.com/css"><a href="https://example.org">ok</a>')
    hits = booktools.external_references(tmp_path)
    assert len(hits) == 2
    with pytest.raises(SystemExit, match="2 external references"):
        booktools.check(tmp_path)


@pytest.mark.book
def test_merged_streams_show_each_printout_once(tmp_path):
    """A cell that prints, flushes, then prints again sends two stdout streams. The page shows them
    merged (``nb_merge_streams``), each line once, and the executed notebook MyST-NB writes beside
    the build keeps them as sent: MyST-NB's in-place merge used to leave the second line twice
    (the duplicated printouts of chapters 01, 03 and 05 in the read of 2026-12-22)."""
    import json

    import nbformat
    from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

    src = tmp_path / "src"
    (src / "chapters").mkdir(parents=True)
    (src / "index.md").write_text("# Demo\n\n```{toctree}\n:glob:\nchapters/*\n```\n")
    nb = new_notebook(cells=[new_markdown_cell("# 4. Demo"), new_code_cell(
        "import sys, time\nprint('alpha line'); sys.stdout.flush(); time.sleep(1.5)\nprint('beta line')")])
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nbformat.write(nb, src / "chapters" / "04_demo.ipynb")
    out = tmp_path / "build" / "html"
    env = {"HRC_BOOK_EXECUTE": "force", "PATH": "/usr/bin:/bin", "HOME": str(tmp_path)}
    proc = subprocess.run([sys.executable, "-m", "sphinx", "-b", "html", "-q", "-c", str(ROOT / "hrc_book"),
                           str(src), str(out)], capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr
    page = "".join(booktools.visible_text((out / "chapters" / "04_demo.html").read_text(), only_outputs=True))
    assert page.count("alpha line") == 1 and page.count("beta line") == 1, page
    executed = json.loads((tmp_path / "build" / "jupyter_execute" / "chapters" / "04_demo.ipynb").read_text())
    text = "".join("".join(o.get("text", "")) for o in executed["cells"][1]["outputs"])
    assert text.count("beta line") == 1, executed["cells"][1]["outputs"]
