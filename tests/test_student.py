"""The student edition (``make student``): the chapters without their solutions, and a book of them.

* The mechanism (``hrc.book.booktools``) on small synthetic notebooks: plain and gated solutions are
  removed, legacy admonition solutions are cut from the text, malformed blocks are refused.
* Every chapter: its student notebook keeps the exercises, stubs and check calls, contains no
  sentence or line of code of an instructor solution, and uses no name that only a solution
  defines (a static check, the sanity check of the chapters without stubs).
* Every student notebook is plain Jupyter markdown (what JupyterLab, VS Code and nbviewer render
  with no extension): numbered exercise headings, the paper's equation numbers as \\tag, no MyST.
* The chapters with stubs are run top to bottom in their student form, as make lab serves them
  (two at a time, nbclient):
  every check call says "not done yet" and nothing raises.
* A one-chapter book is built in both editions (execution off): numbered exercises, collapsed
  solutions in the instructor's, none in the student's. If ``make student`` has built
  ``_build/student/html``, its pages are scanned for solution text too.
"""
from __future__ import annotations

import ast
import builtins
import os
import re
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import nbformat
import pytest
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

from hrc.book import booktools

ROOT = Path(__file__).resolve().parents[1]
CHAPTERS = sorted((ROOT / "chapters").glob("*.ipynb"))
STUDENT_BOOK = ROOT / "_build" / "student" / "html"


def _read(path):
    return nbformat.read(path, as_version=4)


def _student(path):
    return booktools.student_notebook(_read(path), path.name)


def _has_stub(nb) -> bool:
    return any(c.cell_type == "code" and "raise NotImplementedError" in c.source for c in nb["cells"])


STUBBED = [p for p in CHAPTERS if _has_stub(_student(p))]


# --------------------------------------------------------------------------- the mechanism
def _demo():
    nb = new_notebook(cells=[
        new_markdown_cell("# 4. Demo\n\nSome text."),
        new_markdown_cell("## Exercises"),
        new_markdown_cell(":::{exercise} Quick\n:label: ex-04-quick\nWhat is one plus one?\n:::"),
        new_markdown_cell(":::{solution} ex-04-quick\n:class: dropdown\nIt is two, as every abacus in the workshop agrees.\n:::"),
        new_markdown_cell(":::{exercise} Write it\n:label: ex-04-write\nWrite `double`.\n:::"),
        new_code_cell("def double(x):\n    raise NotImplementedError"),
        new_code_cell("print(double)"),
        new_markdown_cell("```{solution-start} ex-04-write\n:class: dropdown\n```\n"
                          "The reference multiplies its argument by two, nothing more."),
        new_code_cell("def double(x):\n    return 2 * x  # the reference answer\n\nprint(double)"),
        new_markdown_cell("Which prints the function, now defined properly by the instructor."),
        new_markdown_cell("```{solution-end}\n```"),
        new_markdown_cell("## Summary\n\nDone."),
    ])
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    return nb


def test_plain_and_gated_solutions_are_removed():
    nb = _demo()
    assert booktools.solution_cells(nb) == [3, 7, 8, 9, 10]
    snb = booktools.student_notebook(nb)
    assert [c.source.split("\n")[0] for c in snb.cells] == [
        "# 4. Demo", "## Exercises", ":::{exercise} Quick", booktools.ANSWER_PROMPT, ":::{exercise} Write it",
        "def double(x):", "print(double)", "## Summary"]
    assert snb.metadata["hrc_edition"] == "student" and nb.metadata.get("hrc_edition") is None
    kept = [c["id"] for i, c in enumerate(nb.cells) if i not in (3, 7, 8, 9, 10)]
    assert [c["id"] for c in snb.cells] == kept[:3] + [f"answer-{nb.cells[3].id}"] + kept[3:]
    nbformat.validate(nbformat.from_dict(snb))


# --------------------------------------------------------------------------- a cell to answer in
def _answers(nb) -> list[int]:
    return [i for i, c in enumerate(nb["cells"]) if c["cell_type"] == "code" and c["source"] == booktools.ANSWER_PROMPT]


def _exercises():
    """Four exercises: gated solution with no stub (its solution has prose after the code), a stub
    with a gated solution, the one-cell ``:::{solution}`` form, and a legacy admonition solution."""
    nb = new_notebook(cells=[
        new_markdown_cell("# 4. Answers"),
        new_markdown_cell(":::{exercise} No stub\n:label: ex-04-nostub\nPlot the gain.\n:::"),
        new_markdown_cell("```{solution-start} ex-04-nostub\n:class: dropdown\n```\nThe gain is plotted below."),
        new_code_cell("gain_plot = plot_the_gain_for_every_speed()"),
        new_markdown_cell("It falls as the speed rises, as the design expects it to."),
        new_markdown_cell("```{solution-end}\n```"),
        new_markdown_cell(":::{exercise} Stub\n:label: ex-04-stub\nWrite `half`.\n:::"),
        new_code_cell("def half(x):\n    raise NotImplementedError"),
        new_code_cell("check_half(half)"),
        new_markdown_cell("```{solution-start} ex-04-stub\n:class: dropdown\n```"),
        new_code_cell("def half(x):\n    return x / 2  # the reference half"),
        new_markdown_cell("```{solution-end}\n```"),
        new_markdown_cell(":::{exercise} Words\n:label: ex-04-words\nWhy does it stop?\n:::"),
        new_markdown_cell(":::{solution} ex-04-words\n:class: dropdown\nBecause the human has left the shared bench.\n:::"),
        new_markdown_cell("1. Why?\n\n:::{admonition} Solution\n:class: dropdown\nBecause the pump was never primed.\n:::"),
        new_markdown_cell("## Summary"),
    ])
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    return nb


def test_an_exercise_without_a_stub_gets_one_answer_cell_where_its_solution_was():
    nb = _exercises()
    snb = booktools.student_notebook(nb)
    heads = [c.source.split("\n")[0] for c in snb.cells]
    assert heads == ["# 4. Answers", ":::{exercise} No stub", booktools.ANSWER_PROMPT, ":::{exercise} Stub",
                     "def half(x):", "check_half(half)", ":::{exercise} Words", booktools.ANSWER_PROMPT, "1. Why?",
                     booktools.ANSWER_PROMPT, "## Summary"]
    ids = [snb.cells[i].id for i in _answers(snb)]
    assert ids == [f"answer-{nb.cells[2].id}", f"answer-{nb.cells[13].id}", f"answer-{nb.cells[14].id}"]
    for i in _answers(snb):                                   # comment only: runs as nothing
        cell = snb.cells[i]
        assert cell.outputs == [] and cell.execution_count is None
        assert all(line.startswith("#") for line in cell.source.splitlines())
        compile(cell.source, "answer", "exec")
    nbformat.validate(nbformat.from_dict(snb))
    frags = booktools.solution_fragments(nb)
    assert booktools.leaks(frags, booktools.notebook_text(snb)) == []
    assert booktools.leaks(frags, booktools.ANSWER_PROMPT) == []
    plain = booktools.plain_notebook(snb, "04_answers.ipynb")
    assert _answers(plain) == _answers(snb)
    assert [plain.cells[i - 1].source.split("\n")[0] for i in _answers(plain)[:2]] == [
        "#### Exercise 4.1 — No stub", "#### Exercise 4.3 — Words"]


def test_the_answer_cells_are_the_same_in_every_write(tmp_path):
    """Deterministic ids: two writes give the same files, and make lab does not take its own
    answer cells for a student's edit (the staleness check of cells_digest)."""
    chapters = tmp_path / "chapters"
    chapters.mkdir()
    nbformat.write(_exercises(), chapters / "04_answers.ipynb")
    assert booktools.student_notebook(_read(chapters / "04_answers.ipynb")) == booktools.student_notebook(
        _read(chapters / "04_answers.ipynb"))
    for plain in (True, False):
        first = [p.read_bytes() for p in booktools.write_student_notebooks(tmp_path / "a", chapters, plain=plain)]
        second = [p.read_bytes() for p in booktools.write_student_notebooks(tmp_path / "b", chapters, plain=plain)]
        assert first == second and booktools.ANSWER_PROMPT.encode() in first[0]
    out = booktools.lab_edition("student", tmp_path / "lab", chapters=chapters, quiet=True)
    served = out / "04_answers.ipynb"
    before = served.read_bytes()
    nb = _read(served)
    assert len(_answers(nb)) == 3
    assert nb.metadata["hrc_lab"]["cells_sha256"] == booktools.cells_digest(nb)
    t = served.stat().st_mtime - 3600
    os.utime(served, (t, t))                                  # older than its chapter: looked at again
    booktools.lab_edition("student", out, chapters=chapters, quiet=True)
    assert served.read_bytes() == before and not (out / "04_answers.updated.ipynb").exists()


def _is_solution_start(cell) -> bool:
    """Independently of booktools: a markdown cell that opens a solution (gated or one cell)."""
    return cell["cell_type"] == "markdown" and re.match(r"\s*(```+|:::+)\{solution(-start)?\}", cell["source"]) is not None


@pytest.mark.parametrize("path", CHAPTERS, ids=[p.name for p in CHAPTERS])
def test_every_stubless_exercise_of_a_chapter_gets_an_answer_cell(path):
    """As many answer cells as exercises directly followed by their solution (no stub in between),
    counted on the instructor notebook; each right after its exercise, in both forms."""
    nb = _read(path)
    cells = nb["cells"]
    exercises = [i for i, c in enumerate(cells) if c["cell_type"] == "markdown" and "{exercise}" in c["source"]]
    stubless = [i for i in exercises if i + 1 < len(cells) and _is_solution_start(cells[i + 1])]
    stubbed = [i for i in exercises if i + 1 < len(cells) and cells[i + 1]["cell_type"] == "code"]
    assert len(stubless) + len(stubbed) == len(exercises)
    labels = [re.search(r":label:\s*(\S+)", cells[i]["source"]).group(1) for i in stubless]
    for snb, exercise in ((_student(path), r"\{exercise\}"), (booktools.plain_notebook(_student(path), path.name),
                                                                r"^#### Exercise \d+\.\d+ — ")):
        answers = _answers(snb)
        assert len(answers) == len(stubless), path.name
        assert all(re.search(exercise, snb["cells"][i - 1]["source"], re.M) for i in answers), path.name
        assert [snb["cells"][i]["id"] for i in answers] == [f"answer-{cells[i + 1]['id']}" for i in stubless]
    snb = _student(path)
    assert [m for i in _answers(snb) for m in re.findall(r":label:\s*(\S+)", snb["cells"][i - 1]["source"])] == labels
    print(f"{path.name}: {len(stubless)} answer cells, {len(stubbed)} stubbed exercises")


def test_fragments_are_the_solutions_own_text_and_code():
    nb = _demo()
    frags = booktools.solution_fragments(nb)
    assert "it is two as every abacus in the workshop agrees" in frags["prose"]
    assert "return2*x#thereferenceanswer" in frags["code"]
    assert not any("double(x)" in c or c == "print(double)" for c in frags["code"])   # the stub's lines
    assert booktools.leaks(frags, booktools.notebook_text(nb))                          # found where they are
    assert booktools.leaks(frags, booktools.notebook_text(booktools.student_notebook(nb))) == []


def test_legacy_admonition_solutions_are_cut_from_the_text():
    nb = new_notebook(cells=[new_markdown_cell(
        "## Exercises\n\n1. Why?\n\n:::{admonition} Solution\n:class: dropdown\nBecause the pump was never primed at all.\n"
        "```python\nprime(pump)\n```\n:::\n\n2. Where?\n\n## Summary\n\nShort.")])
    frags = booktools.solution_fragments(nb)
    assert frags["prose"] and booktools.leaks(frags, booktools.notebook_text(nb))
    text = booktools.student_notebook(nb).cells[0].source
    assert "1. Why?" in text and "2. Where?" in text and "## Summary" in text
    assert "Solution" not in text and "primed" not in text and "prime(pump)" not in text


@pytest.mark.parametrize("cells,match", [
    (["text before\n\n:::{solution} ex-1\n:class: dropdown\nx\n:::"], "after other text"),
    ([":::{solution} ex-1\n:class: dropdown\nx\n:::\n\nmore text"], "holds more than the directive"),
    (["```{solution-start} ex-1\n```", "body"], "has no {solution-end}"),
    (["```{solution-end}\n```"], "without a {solution-start}"),
    (["```{solution-start} ex-1\n```", "```{solution-start} ex-2\n```", "```{solution-end}\n```"], "inside the solution"),
])
def test_malformed_solutions_are_refused(cells, match):
    nb = new_notebook(cells=[new_markdown_cell(c) for c in cells])
    with pytest.raises(booktools.SolutionStructureError, match=match):
        booktools.student_notebook(nb)


# --------------------------------------------------------------------------- every chapter
def _exercise_labels(nb):
    return [m for c in nb["cells"] if c["cell_type"] == "markdown"
            for m in re.findall(r"\{exercise\}.*\n:label:\s*(\S+)", c["source"])]


@pytest.mark.parametrize("path", CHAPTERS, ids=[p.name for p in CHAPTERS])
def test_the_student_notebook_keeps_the_exercises_and_no_solution(path):
    nb, snb = _read(path), _student(path)
    nbformat.validate(nbformat.from_dict(snb))
    assert booktools.solution_cells(snb, path.name) == []
    assert not any(booktools.LEGACY_SOLUTION.search(c["source"]) for c in snb["cells"] if c["cell_type"] == "markdown")
    frags = booktools.solution_fragments(nb, path.name)
    assert frags["prose"] or frags["code"], "no solution text found to check"
    assert booktools.leaks(frags, booktools.notebook_text(nb)), "the fragments must be found in the instructor notebook"
    assert booktools.leaks(frags, booktools.notebook_text(snb)) == []
    assert _exercise_labels(snb) == _exercise_labels(nb)
    kept = {c["source"] for c in snb["cells"]}
    sol = set(booktools.solution_cells(nb, path.name))
    assert all(c["source"] in kept for i, c in enumerate(nb["cells"])
               if i not in sol and not booktools.LEGACY_SOLUTION.search(c["source"]))


def _names(src: str) -> tuple[set[str], set[str]]:
    """(names a cell binds, names it reads), by its syntax tree."""
    tree = ast.parse(src)
    bound, read = set(), set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Name):
            (read if isinstance(node.ctx, ast.Load) else bound).add(node.id)
        elif isinstance(node, (ast.FunctionDef, ast.ClassDef, ast.AsyncFunctionDef)):
            bound.add(node.name)
        elif isinstance(node, ast.arg):
            bound.add(node.arg)
        elif isinstance(node, ast.alias):
            bound.add((node.asname or node.name).split(".")[0])
    return bound, read


@pytest.mark.parametrize("path", CHAPTERS, ids=[p.name for p in CHAPTERS])
def test_the_student_notebook_needs_nothing_from_the_solutions(path):
    """No cell of the student edition reads a name that only a solution cell binds."""
    nb = _read(path)
    sol = set(booktools.solution_cells(nb, path.name))
    only_in_solutions, elsewhere = set(), set(dir(builtins))
    for i, c in enumerate(nb.cells):
        if c.cell_type == "code":
            (only_in_solutions if i in sol else elsewhere).update(_names(c.source)[0])
    only_in_solutions -= elsewhere
    for i, c in enumerate(_student(path)["cells"]):
        if c["cell_type"] == "code":
            bound, read = _names(c["source"])
            missing = (read - bound) & only_in_solutions
            assert not missing, f"student cell {i} reads {sorted(missing)}, which only a solution defines"


# --------------------------------------------------------------------------- run them
def _execute(path: Path, out_dir: Path):
    from nbclient import NotebookClient

    nb = nbformat.from_dict(booktools.plain_notebook(_student(path), path.name))    # as make lab serves it
    t0 = time.perf_counter()
    error = None
    try:
        NotebookClient(nb, timeout=600, kernel_name="python3",
                       resources={"metadata": {"path": str(path.parent)}}).execute()
    except Exception as exc:                                # noqa: BLE001 - reported by the test
        error = f"{type(exc).__name__}: {str(exc)[-1500:]}"
    nbformat.write(nb, out_dir / path.name)
    return path.name, nb, error, time.perf_counter() - t0


def test_the_student_notebooks_with_stubs_run_top_to_bottom(tmp_path):
    assert {p.name[:2] for p in STUBBED} >= {"02", "03", "04", "05", "06", "07"}
    with ThreadPoolExecutor(max_workers=2) as pool:
        results = list(pool.map(lambda p: _execute(p, tmp_path), STUBBED))
    for name, nb, error, _seconds in results:
        assert error is None, f"{name} (student edition) stopped: {error}"
        checks = [c for c in nb.cells if c.cell_type == "code" and "exercises.check_" in c.source]
        assert checks, name
        for c in checks:
            out = "".join(o.get("text", "") for o in c.outputs if o.output_type == "stream")
            assert "not done yet" in out and "Well done" not in out, f"{name}: {c.source!r} printed {out!r}"
        problems = booktools.notebook_output_problems(nb)
        assert not problems, f"{name}: {problems[:3]}"
    print({name: round(seconds, 1) for name, _, _, seconds in results})


# --------------------------------------------------------------------------- the books
def _build(src: Path, out: Path, edition: str):
    env = dict(os.environ, HRC_BOOK_EXECUTE="off", HRC_EDITION=edition)
    proc = subprocess.run([sys.executable, "-m", "sphinx", "-b", "html", "-q", "-c", str(ROOT / "hrc_book"),
                           str(src), str(out)], capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "WARNING" not in proc.stderr and "ERROR" not in proc.stderr, proc.stderr
    return (out / "chapters" / "04_demo.html").read_text()


@pytest.mark.book
def test_a_small_book_in_both_editions(tmp_path):
    nb = _demo()
    frags = booktools.solution_fragments(nb)
    for edition, notebook in (("instructor", nb), ("student", booktools.student_notebook(nb))):
        src = tmp_path / edition
        (src / "chapters").mkdir(parents=True)
        (src / "index.md").write_text("# Demo book\n\n```{toctree}\n:glob:\nchapters/*\n```\n")
        nbformat.write(nbformat.from_dict(notebook), src / "chapters" / "04_demo.ipynb")
        html = _build(src, tmp_path / f"{edition}_html", edition)
        text = "".join(booktools.visible_text(html))
        assert "Exercise 4.1" in text and "Exercise 4.2" in text           # numbered per chapter
        if edition == "instructor":
            assert html.count('class="solution dropdown admonition"') == 2  # both solutions, collapsed
            assert len(booktools.leaks(frags, text)) == len(frags["prose"]) + len(frags["code"])
            assert "Solution to" in text
        else:
            assert "solution" not in html.split("<article")[1].lower().replace("solution-", "")
            assert booktools.leaks(frags, text) == []
            assert "student edition" in html


def test_the_student_command_writes_every_chapter(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "hrc.book.booktools", "student", str(tmp_path), "--no-book"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    written = sorted(p.name for p in (tmp_path / "chapters").glob("*.ipynb"))
    assert written == [p.name for p in CHAPTERS]
    for p in (tmp_path / "chapters").glob("*.ipynb"):
        assert _read(p).metadata["hrc_edition"] == "student"


@pytest.mark.book
@pytest.mark.skipif(not (STUDENT_BOOK / "index.html").exists(), reason="run `make student` to build _build/student/html")
def test_the_built_student_book_shows_no_solution():
    assert booktools.page_leaks(STUDENT_BOOK) == []
    pages = list((STUDENT_BOOK / "chapters").glob("*.html"))
    assert len(pages) == len(CHAPTERS)
    assert any("Exercise 2.5" in p.read_text() for p in pages)


@pytest.mark.parametrize("out", ["", ".", "chapters", str(ROOT), str(ROOT / "chapters")])
def test_the_student_edition_refuses_to_overwrite_the_chapters(out, monkeypatch):
    """An empty path resolves to the working folder: writing the student notebooks there (or into
    chapters/) would delete the instructor chapters. Refused before anything is touched."""
    monkeypatch.chdir(ROOT)
    before = sorted(p.name for p in (ROOT / "chapters").glob("*.ipynb"))
    with pytest.raises(ValueError, match=r"\bout\b"):
        booktools.student(out, book=False)
    with pytest.raises(ValueError, match=r"out_dir"):
        booktools.write_student_notebooks(out)
    assert sorted(p.name for p in (ROOT / "chapters").glob("*.ipynb")) == before


# --------------------------------------------------------------------------- plain Jupyter markdown
def test_myst_is_rewritten_as_plain_jupyter_markdown():
    """Exercise headings numbered as in the book, the paper's equation numbers as \\tag, references
    as text, other directives as quoted blocks; the instructor's solutions marked as such."""
    nb = _demo()
    nb.cells.insert(1, new_markdown_cell(
        "(sec-demo)=\n## The demo section\n\n$$ v = 1 $$ (eq-15)\n\n$$ w = 2 $$ (eq-mine)\n\n"
        "See {eq}`eq-15`, {ref}`sec-demo`, [](#ex-04-write), {numref}`Exercise {number} <ex-04-quick>` and "
        "[the section](#sec-demo).\n\n:::{note} Careful\nA note.\n:::\n\n```python\nx = '(eq-1)'\n```"))
    snb = booktools.plain_notebook(booktools.student_notebook(nb), "04_demo.ipynb")
    text = [c.source for c in snb.cells]
    assert text[1] == ("## The demo section\n\n$$ v = 1 \\tag{15} $$\n\n$$ w = 2 $$\n\nSee (15), The demo section, "
                       "Exercise 4.2, Exercise 4.1 and the section.\n\n> **Careful**\n>\n> A note.\n\n"
                       "```python\nx = '(eq-1)'\n```")
    assert "#### Exercise 4.1 — Quick\n\nWhat is one plus one?" in text
    assert "#### Exercise 4.2 — Write it\n\nWrite `double`." in text
    assert snb.metadata["hrc_edition"] == "student"
    inb = booktools.plain_notebook(nb, "04_demo.ipynb", "instructor")
    itext = "\n".join(c.source for c in inb.cells)
    assert inb.cells[0].source.startswith("> **Instructor edition.**")
    assert "#### Solution to Exercise 4.1 (instructor edition)\n\nIt is two" in itext
    assert "#### Solution to Exercise 4.2 (instructor edition)\n\nThe reference multiplies" in itext
    assert itext.count("*End of the solution to Exercise 4.") == 2
    with pytest.raises(ValueError, match="solutions remain"):
        booktools.plain_notebook(nb, "04_demo.ipynb", "student")
    with pytest.raises(ValueError, match="NN_title"):
        booktools.plain_notebook(nb, "demo.ipynb")


@pytest.mark.parametrize("path", CHAPTERS, ids=[p.name for p in CHAPTERS])
def test_every_student_notebook_is_plain_jupyter_markdown(path):
    """What JupyterLab, VS Code and nbviewer render with no extension: no directive, no (eq-...)
    label, every exercise a heading "Exercise N.k — title", every labelled paper equation tagged."""
    nb = _read(path)
    snb = booktools.plain_notebook(_student(path), path.name)
    md = "\n".join(c["source"] for c in snb["cells"] if c["cell_type"] == "markdown")
    for kind, pat in booktools.MYST_ONLY.items():
        assert not pat.search(booktools._without_code(md)), f"{kind} left in {path.name}"
    n = int(path.name[:2])
    headings = re.findall(r"^#### Exercise (\d+\.\d+) — \S", md, re.M)
    assert headings == [f"{n}.{k}" for k in range(1, len(_exercise_labels(nb)) + 1)]
    labelled = re.findall(r"\$\$[^$]+\$\$\s*\(eq-(\d+)\)", notebook_md(nb))
    assert re.findall(r"\\tag\{(\d+)\}", md) == labelled
    assert "Solution to Exercise" not in md


def notebook_md(nb) -> str:
    return "\n".join(c["source"] for c in nb["cells"] if c["cell_type"] == "markdown")
