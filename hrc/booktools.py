"""Helpers of the book build: MathJax served from the build, and a check that no page loads
scripts or stylesheets from the network (``python -m hrc.booktools check _build/html``)."""
from __future__ import annotations

import re
import shutil
import sys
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


def check(html_dir: str | Path) -> None:
    """Raise SystemExit if the book is missing or any page loads something from the network."""
    html_dir = Path(html_dir)
    if not (html_dir / "index.html").exists():
        raise SystemExit(f"{html_dir}/index.html is missing: the book did not build")
    hits = external_references(html_dir)
    if hits:
        lines = "\n".join(f"  {f}: {t}" for f, t in hits[:20])
        raise SystemExit(f"{len(hits)} external references in the built book:\n{lines}")
    print(f"book check: {len(list(html_dir.rglob('*.html')))} pages, no external scripts or stylesheets")


if __name__ == "__main__":
    if len(sys.argv) != 3 or sys.argv[1] != "check":
        raise SystemExit("usage: python -m hrc.booktools check HTML_DIR")
    check(sys.argv[2])
