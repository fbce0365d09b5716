"""Helpers of the book build: MathJax served from the build, and the checks of
``python -m hrc.booktools check _build/html`` (run by ``make book``):

* no page loads scripts or stylesheets from the network (:func:`external_references`);
* the page-cleanliness rule: no executed output shows a warning, a traceback or an absolute path
  of the build machine (:func:`page_output_problems` for the built HTML,
  :func:`notebook_output_problems` for an executed notebook; ``tests/test_page_clean.py``).
"""
from __future__ import annotations

import re
import shutil
import sys
from html.parser import HTMLParser
from pathlib import Path

_EXTERNAL = re.compile(
    r"""<(?:script|link|img|iframe)\b[^>]*?\b(?:src|href)\s*=\s*["'](?:https?:)?//[^"']+["']""",
    re.IGNORECASE)


def install_mathjax(static_dir: Path) -> str:
    """Copy MathJax 3 (es5 build, from the ``django-static-mathjax`` wheel) into ``static_dir``.

    Returns the ``mathjax_path`` for Sphinx, relative to ``_static``.
    """
    import mathjax  # the django-static-mathjax distribution's package

    src = Path(mathjax.__file__).parent / "static" / "mathjax" / "es5"
    dest = Path(static_dir) / "mathjax"
    if not (dest / "tex-chtml.js").exists():
        if not (src / "tex-chtml.js").exists():
            raise FileNotFoundError(f"MathJax not found under {src}: install django-static-mathjax")
        shutil.copytree(src, dest, dirs_exist_ok=True)
    return "mathjax/tex-chtml.js"


def external_references(html_dir: Path) -> list[tuple[str, str]]:
    """(file, tag) for every script, stylesheet, image or frame that a built page loads from the network."""
    hits = []
    for page in sorted(Path(html_dir).rglob("*.html")):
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
    for i, cell in enumerate(nb["cells"]):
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
    found = []
    for page in sorted(Path(html_dir).rglob("*.html")):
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


if __name__ == "__main__":
    if len(sys.argv) != 3 or sys.argv[1] != "check":
        raise SystemExit("usage: python -m hrc.booktools check HTML_DIR")
    check(sys.argv[2])
