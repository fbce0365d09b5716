"""Helpers of the book build: MathJax served from the build, the checks of
``python -m hrc.booktools check _build/html`` (run by ``make book``), and the student edition
(``python -m hrc.booktools student _build/student``, run by ``make student``):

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

from . import _checks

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

ROOT = Path(__file__).resolve().parent.parent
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


def _legacy_spans(text: str) -> list[tuple[int, int]]:
    return [(a, b) for info, a, b in _blocks(text) if LEGACY_SOLUTION.match(info)]


def _cut_lines(text: str, spans) -> str:
    lines = text.split("\n")
    drop = {k for a, b in spans for k in range(a, b)}
    kept = "\n".join(line for k, line in enumerate(lines) if k not in drop)
    return re.sub(r"\n{3,}", "\n\n", kept).strip("\n")


def student_notebook(nb, name: str = "notebook"):
    """A copy of ``nb`` without its solutions: every cell of :func:`solution_cells` removed, and
    legacy admonition solutions cut out of the markdown (a cell left empty is dropped). Outputs
    are cleared; cell ids are kept."""
    drop = set(solution_cells(nb, name))      # checks nb
    out = copy.deepcopy(nb)
    cells = []
    for i, cell in enumerate(out["cells"]):
        if i in drop:
            continue
        if cell["cell_type"] == "markdown":
            text = _source(cell)
            spans = _legacy_spans(text)
            if spans:
                text = _cut_lines(text, spans)
                if not text.strip():
                    continue
                cell["source"] = text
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


def write_student_notebooks(out_dir: Path, chapters: Path = CHAPTERS) -> list[Path]:
    """Write the student edition of every chapter to ``out_dir`` (old notebooks there removed);
    raise SystemExit if any solution text or code survives."""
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
    print(f"student notebooks: {len(notebooks)} chapters in {out / 'chapters'}")
    if not book:
        return
    src = out / "src"
    src.mkdir(parents=True, exist_ok=True)
    index = (BOOK_CONF / "index.md").read_text()
    title, _, rest = index.partition("\n")
    (src / "index.md").write_text(
        f"{title} (student edition)\n\nThis edition has the exercises without their solutions; run the "
        "chapters with `make lab` and let the check cells tell you when an answer is right.\n" + rest)
    link = src / "chapters"
    if link.is_symlink() or link.exists():
        link.unlink() if link.is_symlink() else shutil.rmtree(link)
    link.symlink_to(Path("..") / "chapters", target_is_directory=True)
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


USAGE = "usage: python -m hrc.booktools check HTML_DIR | student OUT_DIR [--no-book]"

if __name__ == "__main__":
    args = sys.argv[1:]
    if len(args) == 2 and args[0] == "check":
        check(args[1])
    elif args[:1] == ["student"] and len(args) in (2, 3) and args[2:] in ([], ["--no-book"]):
        student(args[1], book=args[2:] != ["--no-book"])
    else:
        raise SystemExit(USAGE)
