"""The book works offline, and the test suite itself cannot reach the network.

Book: a two-page book is built in a temporary folder with the project's ``hrc_book/conf.py``
(MathJax copied into the build): the index with display math and a chapter page with math and
the 3D scene of ``hrc.scene.cell_scene.export_trial_html(hrc.scene.cell_scene.synthetic_log(), ...)`` in an iframe.
Headless Chromium opens both pages with every route off the machine closed (a dead proxy on
127.0.0.1:9 and a host resolver that resolves nothing but localhost) and a network log. We check
that MathJax typeset the math (``mjx-container`` in the DOM after a virtual-time budget), that
the 3D scene is drawn (warm-coloured pixels of the table and the robot in the screenshot; the
page itself has none), and that the network log holds no request to anything but loopback or
local files. If ``make book`` built ``_build/html``, its index and first chapter get the same
math and network checks.

Network: ``tests/conftest.py`` refuses non-loopback connections for the whole suite; here we
check that it does, that loopback still works, and that meshcat's server listens on 127.0.0.1.
"""
from __future__ import annotations

import http.server
import ipaddress
import json
import shutil
import socket
import subprocess
import sys
import threading
import urllib.request
from pathlib import Path
from urllib.parse import urlparse

import numpy as np
import pytest

from hrc.book import browser

ROOT = Path(__file__).resolve().parent.parent
needs_chromium = pytest.mark.skipif(not browser.available(),
                                    reason=f"{browser.CHROMIUM} missing (install with `make chromium`)")
OFFLINE_FLAGS = ("--proxy-server=127.0.0.1:9", "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE localhost",
                 "--net-log-capture-mode=Default")

INDEX_MD = """# Offline test book

The damped pseudo-inverse of eq. (9):

$$ J^* = J^\\top (J J^\\top + \\lambda^2 I)^{-1} $$ (eq-9)

```{toctree}
chapter
```
"""

CHAPTER_MD = """# The cell in 3D

Inline math $I_S = \\lVert x - p_h \\rVert$ and eq. (13):

$$ S_R(k+1) = S_R(k) + \\frac{T_s}{2 r l_i} v(k) $$ (eq-13)

```{raw} html
<iframe id="scene" src="_static/scene.html" width="640" height="420" style="border:0"></iframe>
```
"""


# --------------------------------------------------------------------------- helpers
def chromium(url: str, work: Path, *, screenshot: Path | None = None, budget_ms: int = 10000,
             size=(1024, 900), extra=()) -> tuple[str, dict]:
    """Open ``url`` offline in headless Chromium; return (DOM after the budget, net log JSON)."""
    work.mkdir(parents=True, exist_ok=True)
    netlog = work / f"net-{len(list(work.glob('net-*.json')))}.json"
    profile = work / f"profile-{netlog.stem}"
    cmd = [browser.CHROMIUM, *browser.FLAGS, *OFFLINE_FLAGS, *extra, f"--user-data-dir={profile}",
           f"--log-net-log={netlog}", f"--window-size={size[0]},{size[1]}", f"--virtual-time-budget={budget_ms}"]
    cmd += [f"--screenshot={screenshot}"] if screenshot is not None else ["--dump-dom"]
    proc = subprocess.run([*cmd, url], capture_output=True, text=True, timeout=180)
    shutil.rmtree(profile, ignore_errors=True)
    if screenshot is not None and not screenshot.is_file():
        raise RuntimeError(f"chromium wrote no screenshot: {proc.stderr[-1500:]}")
    text = netlog.read_text()
    if not text.rstrip().endswith("}"):       # a log cut short by the exit: close its event list
        text = text.rstrip().rstrip(",") + "]}"
    return proc.stdout, json.loads(text)


def _local_host(host: str | None) -> bool:
    if not host or host.lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def _addr_host(addr: str) -> str:
    return addr.rsplit(":", 1)[0].strip("[]")


def network_audit(log: dict) -> dict:
    """What a Chromium net log says about traffic off the machine.

    ``page``: URLs requested on behalf of a page (an initiator that is an origin) that are not
    local files or loopback; ``browser``: Chromium's own background requests (no page origin),
    reported, not allowed to get through; ``connected``: non-loopback addresses a TCP socket
    connected to; ``sent``: non-loopback sockets that sent bytes; ``ok_remote``: remote requests
    that completed without a network error.
    """
    c = log["constants"]
    name = {v: k for k, v in c["logEventTypes"].items()}
    page, internal, connected, remote_src, sent, ok_remote = set(), set(), set(), set(), set(), set()
    req_url, req_err = {}, {}
    for e in log["events"]:
        kind, p, src = name.get(e["type"], "?"), e.get("params") or {}, e["source"]["id"]
        if kind == "URL_REQUEST_START_JOB":
            url = p.get("url", "")
            u = urlparse(url)
            if u.scheme in ("file", "data", "blob", "about", "chrome", "devtools") or _local_host(u.hostname):
                continue
            req_url[src] = url
            (internal if p.get("initiator", "not an origin") == "not an origin" else page).add(url)
        elif kind == "REQUEST_ALIVE" and e.get("phase") == 2 and src in req_url:
            req_err[src] = p.get("net_error", 0)
        elif "address" in p and kind in ("TCP_CONNECT", "TCP_CONNECT_ATTEMPT", "UDP_CONNECT", "SOCKET_CONNECT"):
            host = _addr_host(p["address"])
            if not _local_host(host):
                remote_src.add(src)
                if kind.startswith("TCP"):
                    connected.add(p["address"])
        elif kind in ("SOCKET_BYTES_SENT", "UDP_BYTES_SENT") and src in remote_src:
            sent.add(src)
    for src, url in req_url.items():
        if req_err.get(src, -1) == 0:
            ok_remote.add(url)
    return {"page": page, "browser": internal, "connected": connected, "sent": sent, "ok_remote": ok_remote}


def warm_pixels(png: Path) -> int:
    """Pixels clearly redder than blue: the robot's red arms and the tan table. The book's page
    (white, black text, blue links) and meshcat's blue sky have none."""
    from PIL import Image

    a = np.asarray(Image.open(png).convert("RGB")).astype(int)
    return int((a[..., 0] > a[..., 2] + 40).sum())


# --------------------------------------------------------------------------- the book
@pytest.fixture(scope="module")
def book(tmp_path_factory):
    from hrc.scene import cell_scene as scene

    src = tmp_path_factory.mktemp("book_src")
    shutil.copy(ROOT / "hrc_book" / "conf.py", src / "conf.py")
    (src / "_static").mkdir()
    scene.export_trial_html(scene.synthetic_log(duration=4.0), src / "_static" / "scene.html")
    (src / "index.md").write_text(INDEX_MD)
    (src / "chapter.md").write_text(CHAPTER_MD)
    out = src / "_html"
    env = {"HRC_BOOK_EXECUTE": "off", "PATH": "/usr/bin:/bin", "HOME": str(src)}
    proc = subprocess.run([sys.executable, "-m", "sphinx", "-b", "html", "-q", str(src), str(out)],
                          capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert (out / "_static" / "scene.html").is_file()
    return out


@needs_chromium
@pytest.mark.parametrize("page, n_math", [("index.html", 1), ("chapter.html", 2)])
def test_math_is_typeset_offline(book, tmp_path, page, n_math):
    dom, log = chromium((book / page).as_uri(), tmp_path)
    assert "_static/mathjax/tex-chtml.js" in dom          # MathJax from the build ...
    assert dom.count("<mjx-container") >= n_math, "MathJax did not typeset the page"
    audit = network_audit(log)
    assert not audit["page"], f"the page requested {sorted(audit['page'])}"
    assert not audit["connected"] and not audit["sent"] and not audit["ok_remote"], audit


@needs_chromium
def test_scene_is_drawn_and_nothing_leaves(book, tmp_path):
    png = tmp_path / "chapter.png"
    dom_log = chromium((book / "chapter.html").as_uri(), tmp_path, screenshot=png)[1]
    warm = warm_pixels(png)
    # The 640 x 420 scene shows the table and the arms: thousands of warm pixels (about 20,000
    # measured); a page whose WebGL scene failed shows none.
    assert warm > 3000, f"only {warm} scene pixels: the 3D scene was not drawn"
    audit = network_audit(dom_log)
    assert not audit["page"] and not audit["connected"] and not audit["sent"] and not audit["ok_remote"], audit


@needs_chromium
def test_scene_missing_gives_no_scene_pixels(book, tmp_path):
    # Control for the pixel test: the same page with the scene file removed draws no warm pixels.
    alt = tmp_path / "book"
    shutil.copytree(book, alt)
    (alt / "_static" / "scene.html").unlink()
    png = tmp_path / "noscene.png"
    chromium((alt / "chapter.html").as_uri(), tmp_path, screenshot=png, budget_ms=4000)
    assert warm_pixels(png) < 300


@needs_chromium
def test_audit_catches_a_page_that_calls_out(tmp_path):
    # Control for the network check: a page that loads a CDN script and fetches an API is caught
    # (the request is attempted and fails: proxy dead, resolver empty).
    page = tmp_path / "leak.html"
    page.write_text('<html><body><script src="https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-chtml.js"></script>'
                    '<script>fetch("http://example.org/ping").catch(() => 0)</script><p>x</p></body></html>')
    _, log = chromium(page.as_uri(), tmp_path / "c", budget_ms=3000)
    audit = network_audit(log)
    hosts = {urlparse(u).hostname for u in audit["page"]}
    assert {"cdn.jsdelivr.net", "example.org"} <= hosts
    assert not audit["ok_remote"] and not audit["connected"]


BUILT = ROOT / "_build" / "html"


@needs_chromium
@pytest.mark.skipif(not (BUILT / "index.html").is_file(), reason="_build/html not built (run `make book`)")
def test_built_book_offline(tmp_path):
    chapters = sorted((BUILT / "chapters").glob("*.html"))
    pages = [BUILT / "index.html"] + chapters[:1]
    for page in pages:
        dom, log = chromium(page.as_uri(), tmp_path, budget_ms=15000)
        audit = network_audit(log)
        assert not audit["page"] and not audit["connected"] and not audit["ok_remote"], (page, audit)
        if 'class="math' in page.read_text(errors="replace"):
            assert "<mjx-container" in dom, f"{page.name}: math not typeset"


# --------------------------------------------------------------------------- the suite's network guard
def test_outbound_connection_is_refused():
    from conftest import NetworkBlocked

    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.settimeout(2)
        with pytest.raises(NetworkBlocked, match="10.255.255.1"):
            s.connect(("10.255.255.1", 80))
        with pytest.raises(NetworkBlocked):
            s.connect_ex(("10.255.255.1", 80))
    with pytest.raises(OSError, match="blocked"):
        socket.create_connection(("10.255.255.1", 80), timeout=2)
    with pytest.raises(OSError):
        urllib.request.urlopen("http://example.org/", timeout=2)
    with socket.socket(socket.AF_INET6, socket.SOCK_STREAM) as s6:
        with pytest.raises(NetworkBlocked):
            s6.connect(("2001:4860:4860::8888", 443))


def test_loopback_still_works(tmp_path):
    (tmp_path / "hello.txt").write_text("hi")

    class Quiet(http.server.SimpleHTTPRequestHandler):
        def __init__(self, *a, **k):
            super().__init__(*a, directory=str(tmp_path), **k)

        def log_message(self, *a):
            pass

    srv = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Quiet)
    th = threading.Thread(target=srv.serve_forever, daemon=True)
    th.start()
    try:
        port = srv.server_address[1]
        for host in ("127.0.0.1", "localhost"):
            with urllib.request.urlopen(f"http://{host}:{port}/hello.txt", timeout=10) as r:
                assert r.read() == b"hi"
    finally:
        srv.shutdown()
        srv.server_close()
    a, b = socket.socketpair()          # AF_UNIX is local by definition
    a.sendall(b"x")
    assert b.recv(1) == b"x"
    a.close(), b.close()


def test_meshcat_server_binds_loopback_only():
    import psutil

    from hrc.scene import viewer

    with viewer.LocalServer() as srv:
        listening = [c for c in psutil.Process(srv.proc.pid).net_connections(kind="inet")
                     if c.status == psutil.CONN_LISTEN]
        assert len(listening) >= 2                      # ZMQ and the HTTP/websocket port
        assert {c.laddr.ip for c in listening} == {"127.0.0.1"}
        assert srv.web_url.startswith("http://127.0.0.1:")
        with urllib.request.urlopen(srv.web_url, timeout=10) as r:     # through the guard: loopback
            assert r.status == 200
