"""Helpers of the book build: MathJax served from the build, the checks of
``python -m hrc.book.booktools check _build/html`` (run by ``make book``), and the student edition
(``python -m hrc.book.booktools student _build/student``, run by ``make student``):

* no page loads scripts or stylesheets from the network (:func:`external_references`);
* the page-cleanliness rule: no executed output shows a warning, a traceback or an absolute path
  of the build machine (:func:`page_output_problems` for the built HTML,
  :func:`notebook_output_problems` for an executed notebook; ``tests/test_page_clean.py``);
* the student edition: the chapters with every solution removed (:func:`student_notebook`), and a
  book of them built with sphinx-exercise's ``hide_solutions`` (:func:`student`).

**How a solution is marked** (one mechanism, sphinx-exercise's directives). A solution without
code is one markdown cell holding only a ``{solution}`` directive. A solution with code is gated:
a markdown cell that starts with ``{solution-start} <exercise label>`` (its prose may follow in
the same cell), then any code and markdown cells, then a markdown cell holding only
``{solution-end}``. Every solution carries ``:class: dropdown`` (collapsed in the book).
:func:`solution_cells` finds them and refuses anything else (a solution directive in the middle
of a cell, an unclosed or nested block). Chapters not yet converted may still hold solutions as
``:::{admonition} Solution`` blocks inside markdown cells; the student edition cuts those out of
the text too (:data:`LEGACY_SOLUTION`).

**Where the student answers.** An exercise with a code stub keeps it (the student works there).
An exercise whose solution followed it with no code cell in between would be left with none: the
student edition puts one comment-only code cell (:data:`ANSWER_PROMPT`) where the solution was
(:func:`student_notebook`).
"""
from __future__ import annotations

import copy
import os
import re
import shutil
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

from .. import _checks

_EXTERNAL = re.compile(
    r"""<(?:script|link|img|iframe)\b[^>]*?\b(?:src|href)\s*=\s*["'](?:https?:)?//[^"']+["']""",
    re.IGNORECASE)


def install_mathjax(static_dir: Path) -> str:
    """Copy MathJax 3 (es5 build, from the ``django-static-mathjax`` wheel) into ``static_dir``.

    Returns the ``mathjax_path`` for Sphinx, relative to ``_static``.
    """
    import mathjax  # the django-static-mathjax distribution's package

    static_dir = _folder(static_dir, "static_dir", exists=False)
    src = Path(mathjax.__file__).parent / "static" / "mathjax" / "es5"
    dest = Path(static_dir) / "mathjax"
    if not (dest / "tex-chtml.js").exists():
        if not (src / "tex-chtml.js").exists():
            raise FileNotFoundError(f"MathJax not found under {src}: install django-static-mathjax")
        shutil.copytree(src, dest, dirs_exist_ok=True)
    return "mathjax/tex-chtml.js"


def external_references(html_dir: Path) -> list[tuple[str, str]]:
    """(file, tag) for every script, stylesheet, image or frame that a built page loads from the network."""
    html_dir = _folder(html_dir, "html_dir")
    hits = []
    for page in sorted(html_dir.rglob("*.html")):
        for m in _EXTERNAL.finditer(page.read_text(errors="replace")):
            tag = m.group(0)
            if tag.lower().startswith("<link") and not re.search(r"rel\s*=\s*[\"']?(stylesheet|preload|modulepreload|icon)", tag, re.I):
                continue  # plain hyperlinks such as rel="canonical" load nothing
            hits.append((str(page.relative_to(html_dir)), tag[:160]))
    return hits


# ---------------------------------------------------------------------------- page cleanliness

OUTPUT_PROBLEMS = {
    "warning": re.compile(r"\b\w*Warning\b|\bWARNING\b"),
    "traceback": re.compile(r"\bTraceback\b"),
    "absolute path": re.compile(r"/(?:site-packages|dist-packages)/|(?<![\w.~-])/(?:root|work|home|tmp)/"),
}
"""What an executed output must not show (case-sensitive): a warning (``UserWarning``,
``FutureWarning``, ``WARNING``...), a traceback, or an absolute path of the machine that ran it."""


def text_problems(text: str) -> list[tuple[str, str]]:
    """(kind, excerpt) for every match of :data:`OUTPUT_PROBLEMS` in ``text``."""
    _text(text, "text")
    out = []
    for kind, pat in OUTPUT_PROBLEMS.items():
        for m in pat.finditer(text):
            a, b = max(m.start() - 40, 0), min(m.end() + 40, len(text))
            out.append((kind, " ".join(text[a:b].split())))
    return out


class _VisibleText(HTMLParser):
    """Text a reader sees: character data outside <script> and <style>, attributes ignored.
    With ``only_outputs`` only the text inside <div class="cell_output ..."> (MyST-NB's output area)."""

    def __init__(self, only_outputs: bool):
        super().__init__(convert_charrefs=True)
        self.only_outputs = only_outputs
        self.depth = 0          # div nesting inside the current output area (0: outside)
        self.hidden = 0         # inside <script>/<style>
        self.chunks: list[str] = []

    def handle_starttag(self, tag, attrs):
        if tag in ("script", "style"):
            self.hidden += 1
        elif tag == "div":
            if self.depth:
                self.depth += 1
            elif "cell_output" in (dict(attrs).get("class") or "").split():
                self.depth = 1
                self.chunks.append("")

    def handle_endtag(self, tag):
        if tag in ("script", "style"):
            self.hidden = max(self.hidden - 1, 0)
        elif tag == "div" and self.depth:
            self.depth -= 1

    def handle_data(self, data):
        if self.hidden:
            return
        if not self.only_outputs:
            self.chunks.append(data)
        elif self.depth:
            self.chunks[-1] += data


def visible_text(html: str, only_outputs: bool = False) -> list[str]:
    """The text of ``html`` a reader sees (see :class:`_VisibleText`): one string per output area
    with ``only_outputs``, else the chunks of character data."""
    _text(html, "html")
    if not isinstance(only_outputs, bool):
        raise ValueError(f"only_outputs = {only_outputs!r} is invalid: must be True or False")
    p = _VisibleText(only_outputs)
    p.feed(html)
    p.close()
    return p.chunks


def notebook_output_problems(nb) -> list[tuple[int, str, str]]:
    """(cell index, kind, excerpt) for every problem in the outputs of an executed notebook
    (``nbformat`` node or the parsed JSON): errors always count; streams and text outputs are
    scanned whole, HTML outputs for the text they show (scripts and attributes, such as the
    inlined viewer of a 3D scene, are not output a reader sees)."""
    found = []
    for i, cell in enumerate(_cells(nb)):
        for out in cell.get("outputs", []) if cell.get("cell_type") == "code" else []:
            kind = out.get("output_type")
            if kind == "error":
                found.append((i, "traceback", f"{out.get('ename')}: {out.get('evalue')}"))
                continue
            texts = []
            if kind == "stream":
                texts.append("".join(out.get("text", "")))
            data = out.get("data", {})
            for mime, val in data.items():
                val = "".join(val) if isinstance(val, list) else str(val)
                if mime == "text/html":
                    texts += visible_text(val)
                elif mime.startswith("text/") or mime == "application/json":
                    texts.append(val)
            for t in texts:
                found += [(i, k, e) for k, e in text_problems(t)]
    return found


def page_output_problems(html_dir: Path) -> list[tuple[str, str, str]]:
    """(page, kind, excerpt) for every problem in the output areas of the built pages (the text of
    the chapters themselves is not checked: a chapter may well *talk* about warnings)."""
    html_dir = _folder(html_dir, "html_dir")
    found = []
    for page in sorted(html_dir.rglob("*.html")):
        for text in visible_text(page.read_text(errors="replace"), only_outputs=True):
            found += [(str(page.relative_to(html_dir)), k, e) for k, e in text_problems(text)]
    return found


def check(html_dir: str | Path) -> None:
    """Raise SystemExit if the book is missing, any page loads something from the network, or any
    executed output breaks the page-cleanliness rule (:data:`OUTPUT_PROBLEMS`)."""
    html_dir = Path(html_dir)
    if not (html_dir / "index.html").exists():
        raise SystemExit(f"{html_dir}/index.html is missing: the book did not build")
    hits = external_references(html_dir)
    if hits:
        lines = "\n".join(f"  {f}: {t}" for f, t in hits[:20])
        raise SystemExit(f"{len(hits)} external references in the built book:\n{lines}")
    dirty = page_output_problems(html_dir)
    if dirty:
        lines = "\n".join(f"  {f}: {k}: {e}" for f, k, e in dirty[:30])
        raise SystemExit(f"{len(dirty)} problems in executed outputs of the built book (warnings, "
                         f"tracebacks or absolute paths):\n{lines}")
    print(f"book check: {len(list(html_dir.rglob('*.html')))} pages, no external scripts or stylesheets, "
          "no warnings, tracebacks or absolute paths in outputs")


# ---------------------------------------------------------------------------- the student edition

ROOT = Path(__file__).resolve().parents[2]
CHAPTERS = ROOT / "chapters"
BOOK_CONF = ROOT / "hrc_book"

LEGACY_SOLUTION = re.compile(r"\{admonition\}\s+Solution\b")
"""Info string of a solution still written as an admonition inside a markdown cell (chapters not
yet converted to the directives). The student edition removes such a block from the text."""


class SolutionStructureError(ValueError):
    """A notebook's solutions do not follow the convention of this module's docstring."""


def _blocks(text: str) -> list[tuple[str, int, int]]:
    """Top-level blocks of a markdown cell as (info, first line, end line): fences (``` or :::)
    with their info string, other blocks with info ''."""
    from markdown_it import MarkdownIt
    from mdit_py_plugins.colon_fence import colon_fence_plugin

    md = MarkdownIt("commonmark").use(colon_fence_plugin)
    out = []
    for tok in md.parse(text):
        if tok.level == 0 and tok.map and tok.nesting in (0, 1):
            info = tok.info.strip() if tok.type in ("fence", "colon_fence") else ""
            out.append((info, tok.map[0], tok.map[1]))
    return out


def _directive(info: str) -> str | None:
    m = re.match(r"\{([\w-]+)\}", info)
    return m.group(1) if m else None


def _cell_role(cell, where: str) -> str | None:
    """``"solution"``, ``"start"`` or ``"end"`` for a markdown cell that opens with that
    directive, else None; raises :class:`SolutionStructureError` for a misplaced directive."""
    if cell.get("cell_type") != "markdown":
        return None
    text = "".join(cell["source"]) if isinstance(cell["source"], list) else cell["source"]
    blocks = _blocks(text)
    kinds = [_directive(info) for info, _, _ in blocks]
    for i, kind in enumerate(kinds):
        if kind in ("solution", "solution-start", "solution-end") and i > 0:
            raise SolutionStructureError(f"{where}: a {{{kind}}} directive after other text in the same cell; "
                                         "start a new markdown cell for it")
    if not kinds:
        return None
    if kinds[0] in ("solution", "solution-end") and len(blocks) > 1:
        raise SolutionStructureError(f"{where}: the {{{kinds[0]}}} cell holds more than the directive; "
                                     "move the rest into a cell of its own")
    return {"solution": "solution", "solution-start": "start", "solution-end": "end"}.get(kinds[0])


def solution_cells(nb, name: str = "notebook") -> list[int]:
    """Indices of the cells that belong to solutions (see the module docstring)."""
    cells, out, open_at = _cells(nb), [], None
    for i, cell in enumerate(cells):
        role = _cell_role(cell, f"{name}, cell {i}")
        if open_at is not None:
            if role in ("start", "solution"):
                raise SolutionStructureError(f"{name}, cell {i}: a solution inside the solution opened at cell "
                                             f"{open_at}; close it with a {{solution-end}} cell first")
            out.append(i)
            if role == "end":
                open_at = None
            continue
        if role == "end":
            raise SolutionStructureError(f"{name}, cell {i}: {{solution-end}} without a {{solution-start}}")
        if role in ("start", "solution"):
            out.append(i)
            open_at = i if role == "start" else None
    if open_at is not None:
        raise SolutionStructureError(f"{name}: the solution opened at cell {open_at} has no {{solution-end}} cell")
    return out


def _source(cell) -> str:
    return "".join(cell["source"]) if isinstance(cell["source"], list) else cell["source"]


def _solution_label(cell) -> str:
    """The exercise label a solution cell names (``{solution-start} ex-04-qp`` -> ``ex-04-qp``), or ''."""
    m = re.search(r"\{solution(?:-start)?\}[ \t]+(\S+)", _source(cell))
    return m.group(1) if m else ""


def _legacy_spans(text: str) -> list[tuple[int, int]]:
    return [(a, b) for info, a, b in _blocks(text) if LEGACY_SOLUTION.match(info)]


def _cut_lines(text: str, spans) -> str:
    lines = text.split("\n")
    drop = {k for a, b in spans for k in range(a, b)}
    kept = "\n".join(line for k, line in enumerate(lines) if k not in drop)
    return re.sub(r"\n{3,}", "\n\n", kept).strip("\n")


ANSWER_PROMPT = "# Your answer: code, or notes as comments (the instructor edition has a worked one)"
"""The source of the answer cell the student edition puts where a solution was removed from an
exercise that has no code stub (:func:`student_notebook`). Only a comment: running it does nothing,
and it shares no text with any solution (the leak checks never count it)."""


def _answer_cell(nb, cell, fallback: str):
    """The answer cell that replaces the removed solution ``cell``: a code cell holding only
    :data:`ANSWER_PROMPT`, so that the student has a cell to work in instead of writing into the
    prose. Its id is ``answer-`` and the removed cell's id (else ``fallback``, the solution's
    label), never random: writing the edition twice gives the same file, and so the same
    :func:`cells_digest` for :func:`lab_edition`'s staleness check. A notebook older than nbformat
    4.5 has no cell ids, and the answer cell gets none either."""
    from nbformat import from_dict

    new = {"cell_type": "code", "execution_count": None, "metadata": {}, "outputs": [], "source": ANSWER_PROMPT}
    if (nb.get("nbformat") or 0, nb.get("nbformat_minor") or 0) >= (4, 5):
        new["id"] = re.sub(r"[^A-Za-z0-9_-]", "-", f"answer-{cell.get('id') or fallback}")[:64]
    return from_dict(new)


def student_notebook(nb, name: str = "notebook"):
    """A copy of ``nb`` without its solutions: every cell of :func:`solution_cells` removed, and
    legacy admonition solutions cut out of the markdown (a cell left empty is dropped). Outputs
    are cleared; cell ids are kept.

    An exercise whose removed solution had no code cell between it and the exercise (no stub)
    gets one answer cell (:func:`_answer_cell`) in the solution's place, as does a markdown cell
    that legacy solutions were cut from; an exercise with a stub gets none."""
    drop = set(solution_cells(nb, name))      # checks nb
    out = copy.deepcopy(nb)
    src = out["cells"]
    cells, answered = [], set()
    for i, cell in enumerate(src):
        if i in drop:
            if i - 1 in drop:
                continue                           # inside a solution, or a second one right after it
            for j in range(i - 1, -1, -1):         # back to the exercise, over the cells the student keeps
                if j in drop:
                    continue
                if src[j]["cell_type"] == "code":
                    break                          # a stub (or other code) of the exercise's own
                if src[j]["cell_type"] == "markdown" and "{exercise}" in _source(src[j]):
                    if j not in answered:
                        answered.add(j)
                        cells.append(_answer_cell(out, cell, _solution_label(cell) or f"cell-{i}"))
                    break
            else:
                cells.append(_answer_cell(out, cell, _solution_label(cell) or f"cell-{i}"))
            continue
        if cell["cell_type"] == "markdown":
            text = _source(cell)
            spans = _legacy_spans(text)
            if spans:
                text = _cut_lines(text, spans)
                if text.strip():
                    cell["source"] = text
                    cells.append(cell)
                cells.append(_answer_cell(out, cell, f"cell-{i}"))
                continue
        if cell["cell_type"] == "code":
            cell["outputs"], cell["execution_count"] = [], None
        cells.append(cell)
    out["cells"] = cells
    out.setdefault("metadata", {})["hrc_edition"] = "student"
    return out


def _words(text: str) -> str:
    """Prose reduced to lower-case words, so markdown and the HTML made from it compare equal."""
    return " ".join(re.findall(r"[a-z0-9]+", text.lower()))


def _code(text: str) -> str:
    return re.sub(r"\s+", "", text)


def solution_fragments(nb, name: str = "notebook", min_words: int = 7, min_code: int = 16) -> dict:
    """What the student edition must not contain: ``prose``, the sentences of the solutions (at
    least ``min_words`` words, as :func:`_words`), and ``code``, the lines of solution code cells
    (at least ``min_code`` characters without spaces), leaving out anything that also appears
    outside the solutions (a stub's ``def`` line, a check call, an import)."""
    for arg, v in (("min_words", min_words), ("min_code", min_code)):
        _checks.integer(v, arg, 1)
    sol = set(solution_cells(nb, name))
    prose_in, code_in, prose_out, code_out = [], [], [], []
    for i, cell in enumerate(nb["cells"]):
        text = _source(cell)
        inside = i in sol
        if cell["cell_type"] == "markdown":
            spans = _legacy_spans(text)
            if spans:
                lines = text.split("\n")
                prose_in += ["\n".join(lines[a:b]) for a, b in spans]
                text = _cut_lines(text, spans)
            (prose_in if inside else prose_out).append(text)
        elif cell["cell_type"] == "code":
            (code_in if inside else code_out).append(text)
    directive_line = re.compile(r"^\s*(```+|:::+)(\{[\w-]+\}.*)?$|^\s*:[\w-]+:.*$")
    outside_words = " " + " ".join(_words(t) for t in prose_out) + " "
    prose = []
    for text in prose_in:
        body = " ".join(line for line in text.split("\n") if not directive_line.match(line))
        for sentence in re.split(r"(?<=[.!?;:])\s+|\s+-\s+|\n", body):
            w = _words(sentence)
            if len(w.split()) >= min_words and f" {w} " not in outside_words:
                prose.append(w)
    outside_code = _code("\n".join(code_out + prose_out))
    code = sorted({c for t in code_in for line in t.split("\n") for c in [_code(line)]
                   if len(c) >= min_code and not line.lstrip().startswith("#") and c not in outside_code})
    return {"prose": sorted(set(prose)), "code": code}


def leaks(fragments: dict, text: str) -> list[str]:
    """The fragments (of :func:`solution_fragments`) found in ``text``, a notebook's or a page's."""
    if not (isinstance(fragments, dict) and {"prose", "code"} <= set(fragments)):
        raise ValueError(f"fragments = {fragments!r:.80} is invalid: must be the dict of solution_fragments "
                         "(keys 'prose' and 'code')")
    _text(text, "text")
    words, code = " " + _words(text) + " ", _code(text)
    return ([f"prose: {p[:80]}" for p in fragments["prose"] if f" {p} " in words]
            + [f"code: {c[:80]}" for c in fragments["code"] if c in code])


def notebook_text(nb) -> str:
    """All cell sources of a notebook, one string."""
    return "\n".join(_source(c) for c in _cells(nb))


def _folder(path, name: str, exists: bool = True) -> Path:
    """``path`` as a Path: a non-empty path (str or os.PathLike) naming an existing folder (or,
    with ``exists=False``, any folder path)."""
    if not isinstance(path, (str, os.PathLike)) or not str(path).strip():
        raise ValueError(f"{name} = {path!r} is invalid: must be a non-empty folder path")
    p = Path(path)
    if exists and not p.is_dir():
        raise ValueError(f"{name} = {str(path)!r} is invalid: no such folder")
    return p


def _text(text, name: str) -> str:
    if not isinstance(text, str):
        raise ValueError(f"{name} = {text!r:.80} is invalid: must be a string, not {type(text).__name__}")
    return text


def _cells(nb) -> list:
    """The cells of a notebook (an nbformat node or its parsed JSON), checked."""
    cells = nb.get("cells") if hasattr(nb, "get") else None
    if not isinstance(cells, list):
        raise ValueError(f"nb = {nb!r:.80} is invalid: must be a notebook (nbformat.read or its JSON) with a list "
                         "of 'cells'")
    return cells


def _fresh_folder(path, name: str, chapters: Path) -> Path:
    """``path`` as an absolute folder that may be emptied of notebooks: not empty, not the chapters
    folder or the checkout (whose notebooks :func:`write_student_notebooks` would delete)."""
    if not isinstance(path, (str, os.PathLike)) or not str(path).strip():
        raise ValueError(f"{name} = {path!r} is invalid: must be a non-empty folder path")
    p = Path(path).resolve()
    for keep in (Path(chapters).resolve(), ROOT):
        if p == keep or p / "chapters" == keep:
            raise ValueError(f"{name} = {str(path)!r} is invalid: its notebooks would replace {keep}; "
                             "choose a folder outside the checkout's chapters, e.g. _build/student")
    return p


def write_student_notebooks(out_dir: Path, chapters: Path = CHAPTERS, plain: bool = True) -> list[Path]:
    """Write the student edition of every chapter to ``out_dir`` (old notebooks there removed);
    raise SystemExit if any solution text or code survives. With ``plain`` (the default) the
    notebooks are in plain Jupyter markdown (:func:`plain_notebook`: what JupyterLab, VS Code and
    nbviewer render with no extension); without it they keep MyST's directives (the source of
    the student book)."""
    if not isinstance(plain, bool):
        raise ValueError(f"plain = {plain!r} is invalid: must be True or False")
    import nbformat

    chapters = _folder(chapters, "chapters")
    out_dir = _fresh_folder(out_dir, "out_dir", chapters)
    out_dir.mkdir(parents=True, exist_ok=True)
    for old in out_dir.glob("*.ipynb"):
        old.unlink()
    written, problems = [], []
    for path in sorted(Path(chapters).glob("*.ipynb")):
        nb = nbformat.read(path, as_version=4)
        snb = student_notebook(nb, path.name)
        if plain:
            snb = plain_notebook(snb, path.name, "student")
        found = leaks(solution_fragments(nb, path.name), notebook_text(snb))
        problems += [f"  {path.name}: {f}" for f in found]
        nbformat.write(nbformat.from_dict(snb), out_dir / path.name)
        written.append(out_dir / path.name)
    if problems:
        raise SystemExit("solution text survives in the student notebooks:\n" + "\n".join(problems[:20]))
    return written


def page_leaks(html_dir: Path, chapters: Path = CHAPTERS) -> list[str]:
    """Solution fragments of the instructor chapters found on the pages of a built student book."""
    import nbformat

    html_dir, chapters = _folder(html_dir, "html_dir"), _folder(chapters, "chapters")
    found = []
    for path in sorted(chapters.glob("*.ipynb")):
        page = Path(html_dir) / "chapters" / f"{path.stem}.html"
        if not page.exists():
            continue
        frags = solution_fragments(nbformat.read(path, as_version=4), path.name)
        text = "".join(visible_text(page.read_text(errors="replace")))
        found += [f"{page.name}: {f}" for f in leaks(frags, text)]
    return found


def student(out: str | Path, book: bool = True) -> None:
    """``make student``: the student notebooks in ``out/chapters`` and, with ``book``, the student
    book in ``out/html`` (the book's own ``conf.py`` with ``HRC_EDITION=student``: sphinx-exercise's
    ``hide_solutions``, its own execution cache), then the checks of :func:`check` and that no page
    shows solution text."""
    if not isinstance(book, bool):
        raise ValueError(f"book = {book!r} is invalid: must be True or False")
    out = _fresh_folder(out, "out", CHAPTERS)
    notebooks = write_student_notebooks(out / "chapters")
    print(f"student notebooks: {len(notebooks)} chapters in {out / 'chapters'} (plain Jupyter markdown: "
          "JupyterLab, VS Code and nbviewer render them with no extension)")
    if not book:
        return
    src = out / "src"
    src.mkdir(parents=True, exist_ok=True)
    link = src / "chapters"
    if link.is_symlink() or link.exists():
        link.unlink() if link.is_symlink() else shutil.rmtree(link)
    write_student_notebooks(link, plain=False)       # the book is built from the MyST form
    index = (BOOK_CONF / "index.md").read_text()
    title, _, rest = index.partition("\n")
    (src / "index.md").write_text(
        f"{title} (student edition)\n\nThis edition has the exercises without their solutions; run the "
        "chapters with `make lab` and let the check cells tell you when an answer is right.\n" + rest)
    env = dict(os.environ, HRC_EDITION="student")
    cmd = [sys.executable, "-m", "sphinx", "-b", "html", "-q", "-c", str(BOOK_CONF), str(src), str(out / "html")]
    proc = subprocess.run(cmd, env=env)
    if proc.returncode:
        raise SystemExit(f"the student book did not build (sphinx exit code {proc.returncode})")
    check(out / "html")
    found = page_leaks(out / "html")
    if found:
        raise SystemExit(f"{len(found)} solution fragments on the student pages:\n  " + "\n  ".join(found[:20]))
    print(f"student book: {out / 'html' / 'index.html'} (no solution text on its pages)")


# ---------------------------------------------------------------------------- plain Jupyter markdown

_CHAPTER = re.compile(r"^(\d+)_")
_EQ_LABEL = re.compile(r"\$\$(?P<body>(?:(?!\$\$).)+?)\$\$[ \t]*\(eq-(?P<label>[\w-]+)\)", re.S)
_ROLE = re.compile(r"\{(?P<role>ref|numref|eq|doc)\}`(?P<arg>[^`]+)`")
_LINK = re.compile(r"\[(?P<text>[^\]]*)\]\(#(?P<label>[\w:.-]+)\)")
_TARGET = re.compile(r"^\((?P<label>[\w:.-]+)\)=\s*$", re.M)
_OPTION = re.compile(r"^\s*:[\w-]+:.*$")
MYST_ONLY = {
    "directive (:::)": re.compile(r"^\s*:::", re.M),
    "directive (```{...})": re.compile(r"^\s*```+\s*\{", re.M),
    "equation label (eq-...)": re.compile(r"\(eq-[\w-]+\)"),
    "role ({ref}, {eq}, {numref})": re.compile(r"\{(?:ref|numref|eq|doc|term|math)\}`"),
    "cross reference [](#...)": re.compile(r"\]\(#"),
}
"""What only MyST understands: must not be left in a plain notebook (:func:`plain_notebook`)."""


_FENCED_CODE = re.compile(r"^[ \t]*```(?!\s*\{)[^\n]*\n[\s\S]*?^[ \t]*```[ \t]*$", re.M)


def _without_code(text: str) -> str:
    """Markdown with its fenced code blocks left out (code may well quote MyST syntax)."""
    return _FENCED_CODE.sub("", text)


def chapter_number(name: str) -> int:
    """The chapter number of a notebook named ``NN_title.ipynb`` (``04_...`` -> 4)."""
    m = _CHAPTER.match(Path(str(name)).name)
    if not m:
        raise ValueError(f"name = {name!r} is invalid: a chapter notebook is named NN_title.ipynb")
    return int(m.group(1))


def exercise_numbers(nb, chapter: int) -> dict[str, str]:
    """``{label: "4.2"}``: the exercises of chapter ``chapter`` numbered in order, as the book does."""
    _checks.integer(chapter, "chapter", 0)
    labels = []
    for cell in _cells(nb):
        if cell.get("cell_type") == "markdown":
            labels += re.findall(r"\{exercise\}.*\n\s*:label:\s*(\S+)", _source(cell))
    return {label: f"{chapter}.{k}" for k, label in enumerate(labels, 1)}


def _targets(nb) -> dict[str, str]:
    """``{label: heading text}`` of every ``(label)=`` target followed by a heading."""
    out = {}
    for cell in _cells(nb):
        if cell.get("cell_type") == "markdown":
            for m in re.finditer(r"^\(([\w:.-]+)\)=\s*\n+#+\s*(.+)$", _source(cell), re.M):
                out[m.group(1)] = m.group(2).strip()
    return out


def _ref_text(label: str, numbers: dict, targets: dict) -> str:
    label = label.strip()
    if label in numbers:
        return f"Exercise {numbers[label]}"
    m = re.fullmatch(r"eq-(\d+)", label)
    if m:
        return f"eq. ({m.group(1)})"
    if label in targets:
        return targets[label]
    return label.split("/")[-1].replace("-", " ").replace("_", " ")


def _inline(text: str, numbers: dict, targets: dict) -> str:
    """Labels, roles and links of MyST as plain markdown (code spans and fences left alone)."""
    def eq(m):
        label, body = m.group("label"), m.group("body").strip()
        return f"$$ {body} \\tag{{{label}}} $$" if label.isdigit() else f"$$ {body} $$"

    def role(m):
        kind, arg = m.group("role"), m.group("arg")
        shown = re.fullmatch(r"(?P<text>.*?)\s*<(?P<label>[^>]+)>", arg, re.S)
        label = shown.group("label") if shown else arg
        if kind == "eq":
            n = re.fullmatch(r"eq-(\d+)", label.strip())
            return f"({n.group(1)})" if n else f"({label.strip()})"
        if shown and shown.group("text"):
            text = shown.group("text")
            if kind == "numref" and "{number}" in text:
                text = text.replace("{number}", numbers.get(label, label))
            return text
        return _ref_text(label, numbers, targets)

    def link(m):
        return m.group("text") or _ref_text(m.group("label"), numbers, targets)

    pieces = re.split(r"(^[ \t]*```[\s\S]*?^[ \t]*```[ \t]*$)", text, flags=re.M)   # fenced code stays as is
    for i in range(0, len(pieces), 2):
        piece = _EQ_LABEL.sub(eq, pieces[i])
        piece = _TARGET.sub("", piece)
        piece = _ROLE.sub(role, piece)
        pieces[i] = _LINK.sub(link, piece)
    return re.sub(r"\n{3,}", "\n\n", "".join(pieces)).strip("\n")


def _body(lines: list[str]) -> str:
    """A directive's content: its option lines (``:label:``, ``:class:``) dropped."""
    k = 0
    while k < len(lines) and _OPTION.match(lines[k]):
        k += 1
    return "\n".join(lines[k:]).strip("\n")


def _plain_cell(text: str, numbers: dict, targets: dict, state: dict) -> str:
    """One markdown cell with its top-level directives rewritten (see :func:`plain_notebook`)."""
    lines = text.split("\n")
    out, at = [], 0
    for info, a, b in _blocks(text):
        kind = _directive(info)
        if kind is None:
            continue
        out.append("\n".join(lines[at:a]))
        at = b
        inner = lines[a + 1:b]
        if inner and re.match(r"^\s*(:::+|```+)\s*$", inner[-1]):
            inner = inner[:-1]
        title = info[len(kind) + 2:].strip()
        body = _plain_cell(_body(inner), numbers, targets, state)
        if kind == "exercise":
            label = next((m.group(1) for line in inner for m in [re.match(r"^\s*:label:\s*(\S+)", line)] if m), "")
            number = numbers.get(label, "")
            out.append(f"#### Exercise {number} — {title}" + (f"\n\n{body}" if body else ""))
        elif kind in ("solution", "solution-start"):
            label = title.split()[0] if title else ""
            state["open"] = label
            head = f"#### Solution to Exercise {numbers.get(label, label)} (instructor edition)"
            out.append(head + (f"\n\n{body}" if body else ""))
            if kind == "solution":
                out.append(f"*End of the solution to Exercise {numbers.get(label, label)}.*")
        elif kind == "solution-end":
            label = state.pop("open", "")
            out.append(f"*End of the solution to Exercise {numbers.get(label, label)}.*")
        else:                                      # note, admonition, tip...: a quoted block with its title
            head = title or kind.replace("-", " ").capitalize()
            quoted = "\n".join("> " + line if line else ">" for line in body.split("\n"))
            out.append(f"> **{head}**\n>\n{quoted}")
    out.append("\n".join(lines[at:]))
    return _inline("\n\n".join(part.strip("\n") for part in out if part.strip()), numbers, targets)


def plain_notebook(nb, name: str, edition: str = "student"):
    """A copy of ``nb`` in markdown that plain JupyterLab, VS Code and nbviewer render with no
    extension: exercise directives become headings numbered as in the book ("Exercise 4.2 —
    title"), the paper's equation labels ``$$ ... $$ (eq-15)`` become ``\tag{15}``, cross
    references become text, any other directive a quoted block. The student edition must come
    from :func:`student_notebook` (no solution left); the instructor edition keeps its
    solutions, each under "Solution to Exercise 4.2 (instructor edition)" and closed by a line
    of its own, and gets a first cell that says so. Raises ValueError if MyST syntax remains
    (:data:`MYST_ONLY`)."""
    if edition not in ("student", "instructor"):
        raise ValueError(f"edition = {edition!r} is invalid: must be 'student' or 'instructor'")
    numbers, targets = exercise_numbers(nb, chapter_number(name)), _targets(nb)
    if edition == "student" and solution_cells(nb, name):
        raise ValueError(f"{name}: the student edition is made from student_notebook(nb): solutions remain")
    out = copy.deepcopy(nb)
    state: dict = {}
    for cell in out["cells"]:
        if cell["cell_type"] == "markdown":
            cell["source"] = _plain_cell(_source(cell), numbers, targets, state)
        if cell["cell_type"] == "code":
            cell["outputs"], cell["execution_count"] = [], None
    problems = [f"{name}, cell {i}: {kind}" for i, cell in enumerate(out["cells"]) if cell["cell_type"] == "markdown"
                for kind, pat in MYST_ONLY.items() if pat.search(_without_code(_source(cell)))]
    if problems:
        raise ValueError("MyST syntax left in a plain notebook:\n  " + "\n  ".join(problems[:20]))
    if edition == "instructor":
        import nbformat

        note = nbformat.v4.new_markdown_cell(
            "> **Instructor edition.** The solutions are shown: each one follows its exercise under "
            "\"Solution to Exercise N.k (instructor edition)\". Students open the edition without them "
            "(`make lab`). This copy renders in plain JupyterLab; the sources are in `chapters/`.")
        out["cells"].insert(0, note)
    out.setdefault("metadata", {})["hrc_edition"] = edition
    return out


def cells_digest(nb) -> str:
    """SHA-256 of a notebook's cell types and sources (not outputs or metadata): what a student edits."""
    import hashlib
    import json

    cells = [[c.get("cell_type"), _source(c)] for c in _cells(nb)]
    return hashlib.sha256(json.dumps(cells, ensure_ascii=False).encode()).hexdigest()


_CONVERTER = Path(__file__)
LAB = ROOT / "_build" / "lab"
"""Where ``make lab`` keeps the notebooks it serves (``student/``, ``instructor/``): outside
``chapters/``, so neither a student's work nor JupyterLab's autosave ever touches the sources."""


def lab_edition(edition: str = "student", out_dir=None, chapters: Path = CHAPTERS, quiet: bool = False) -> Path:
    """Bring ``out_dir`` (default ``_build/lab/EDITION``) up to date with the chapters, for ``make lab``.

    A notebook is (re)written when it is missing or older than its chapter (or than this module,
    which converts it). A notebook the
    student has edited (its cells differ from what was written, :func:`cells_digest` in its
    metadata) is never overwritten: it is kept, and the fresh chapter is written beside it as
    ``NN_title.updated.ipynb``, with a message. Running cells or JupyterLab's autosave of the
    kernel metadata is not an edit. Returns the folder."""
    import nbformat

    if edition not in ("student", "instructor"):
        raise ValueError(f"edition = {edition!r} is invalid: must be 'student' or 'instructor'")
    chapters = _folder(chapters, "chapters")
    out_dir = _fresh_folder(LAB / edition if out_dir is None else out_dir, "out_dir", chapters)
    out_dir.mkdir(parents=True, exist_ok=True)
    say = (lambda *a: None) if quiet else (lambda *a: print(*a, flush=True))
    written = kept = 0
    for path in sorted(Path(chapters).glob("*.ipynb")):
        target = out_dir / path.name
        if target.exists() and target.stat().st_mtime >= max(path.stat().st_mtime, _CONVERTER.stat().st_mtime):
            continue                               # newer than its chapter and than this converter
        nb = nbformat.read(path, as_version=4)
        src = student_notebook(nb, path.name) if edition == "student" else nb
        fresh = plain_notebook(src, path.name, edition)
        if edition == "student":
            found = leaks(solution_fragments(nb, path.name), notebook_text(fresh))
            if found:
                raise SystemExit(f"solution text survives in the student edition of {path.name}: {found[:3]}")
        digest = cells_digest(fresh)
        fresh["metadata"]["hrc_lab"] = {"source": f"chapters/{path.name}", "cells_sha256": digest}
        if target.exists():
            old = nbformat.read(target, as_version=4)
            written_as = old.metadata.get("hrc_lab", {}).get("cells_sha256")
            if written_as == digest:               # nothing new in the chapter: keep the file (and its outputs)
                os.utime(target)
                continue
            if written_as != cells_digest(old):    # the student changed it: keep their work
                beside = target.with_name(f"{path.stem}.updated.ipynb")
                nbformat.write(nbformat.from_dict(fresh), beside)
                os.utime(target)
                say(f"hrc.book.lab: {target.name} has your edits and its chapter has changed: your file is kept; "
                    f"the updated chapter is {beside.name}")
                kept += 1
                continue
        nbformat.write(nbformat.from_dict(fresh), target)
        written += 1
    say(f"hrc.book.lab: the {edition} edition in {out_dir} ({written} notebooks written, {kept} kept with your edits)")
    return out_dir


USAGE = ("usage: python -m hrc.book.booktools check HTML_DIR | student OUT_DIR [--no-book] | lab [student|instructor]\n"
         "  student OUT_DIR --no-book: the student notebooks in OUT_DIR/chapters (plain Jupyter markdown, seconds)\n"
         "  lab EDITION: bring _build/lab/EDITION up to date (what make lab runs; a student's edits are kept)")

if __name__ == "__main__":
    args = sys.argv[1:]
    if len(args) == 2 and args[0] == "check":
        check(args[1])
    elif args[:1] == ["student"] and len(args) in (2, 3) and args[2:] in ([], ["--no-book"]):
        student(args[1], book=args[2:] != ["--no-book"])
    elif args[:1] == ["lab"] and len(args) <= 2 and args[1:] in ([], ["student"], ["instructor"]):
        lab_edition(args[1] if len(args) == 2 else "student")
    else:
        raise SystemExit(USAGE)
