"""Test-suite wide settings: no outbound network.

Every Python socket's ``connect``/``connect_ex`` (and so ``socket.create_connection``, urllib,
requests, asyncio and tornado clients) is refused unless it goes to a loopback address
(127.0.0.0/8, ::1, "localhost") or is an AF_UNIX socket. Loopback stays open because the
suite's own servers use it: nbmake's Jupyter kernels (ZMQ, which uses libzmq's C sockets
anyway), meshcat's bridge (``hrc.scene.viewer.LocalServer``) and dask's LocalCluster. Worker processes
forked from the test process inherit the guard. ``NetworkBlocked`` is an ``OSError`` so callers
that handle a missing network see the ordinary failure type, with a message saying why.

pytest-socket (installed) resets ``socket.socket.connect`` to the connect it saved at import
after every test (``_remove_restrictions``), which would silently drop a plain monkeypatch after
the first test. So the guard is installed at configure time, re-installed before each test's
setup (before any fixture runs), and pytest-socket's saved connect is pointed at the guard: its
"restore" then restores the guard, and its own ``--allow-hosts`` checks still compose with ours.
"""
from __future__ import annotations

import ipaddress
import socket

import pytest


class NetworkBlocked(OSError):
    """Raised for a connection attempt to a non-loopback address during the tests."""


_REAL_CONNECT = socket.socket.connect
_REAL_CONNECT_EX = socket.socket.connect_ex
_LOOPBACK_NAMES = {"localhost", "localhost.localdomain", "ip6-localhost"}


def is_loopback(family, address) -> bool:
    """Whether ``address`` of a socket of ``family`` stays on this machine."""
    if family == getattr(socket, "AF_UNIX", object()):
        return True
    if not isinstance(address, tuple) or not address:
        return False
    host = address[0]
    if isinstance(host, bytes):
        host = host.decode()
    host = str(host).split("%")[0]            # IPv6 scope id
    if host.lower() in _LOOPBACK_NAMES:
        return True
    try:
        ip = ipaddress.ip_address(host)
    except ValueError:
        return False                          # a host name other than localhost: refused, no DNS
    mapped = getattr(ip, "ipv4_mapped", None)
    return ip.is_loopback or (mapped is not None and mapped.is_loopback)


def _guard(sock, address) -> None:
    if not is_loopback(sock.family, address):
        raise NetworkBlocked(f"outbound connection to {address!r} blocked by tests/conftest.py "
                             "(the test suite runs offline; only loopback is allowed)")


def _connect(self, address):
    _guard(self, address)
    return _REAL_CONNECT(self, address)


def _connect_ex(self, address):
    _guard(self, address)
    return _REAL_CONNECT_EX(self, address)


def _install() -> None:
    socket.socket.connect = _connect
    socket.socket.connect_ex = _connect_ex
    try:
        import pytest_socket
    except ImportError:
        return
    pytest_socket._true_connect = _connect


def _uninstall() -> None:
    socket.socket.connect = _REAL_CONNECT
    socket.socket.connect_ex = _REAL_CONNECT_EX
    try:
        import pytest_socket
    except ImportError:
        return
    pytest_socket._true_connect = _REAL_CONNECT


def guard_active() -> bool:
    return socket.socket.connect is _connect and socket.socket.connect_ex is _connect_ex


@pytest.hookimpl(tryfirst=True)
def pytest_configure(config):
    _install()


# The files that cost the most CPU time, most expensive first (measured with `pytest -n 0 --durations`
# and /usr/bin/time, 2026-12-22, issue 29). `make test` runs them first (--dist loadfile with
# --no-loadscope-reorder keeps this order) so the two workers finish together: by default xdist starts
# the files with the most tests first, which leaves the one-test notebooks and the few-test study
# checks to the end, where one of them can keep a worker busy minutes after the other is done.
# Only the order changes; a file missing here runs after these, in collection order.
SLOW_FIRST = (
    "tests/test_student.py",                    # the student editions of 8 chapters, executed
    "tests/test_page_clean.py",                 # chapters 01, 08 and 11, executed
    "tests/test_study_asset.py",                # two 2-participant studies (CLI and fixed order)
    "tests/test_packaging.py",                  # a wheel, a venv and the installed package's study
    "chapters/10_user_study.ipynb",
    "chapters/07_integrated_mpc.ipynb",
    "chapters/06_trust_model.ipynb",
    "chapters/12_be_the_worker.ipynb",
    "chapters/09_four_conditions.ipynb",
    "tests/test_determinism.py",
    "tests/test_safety.py",
    "tests/test_study.py",
)


def pytest_collection_modifyitems(session, config, items):
    """Run the files of :data:`SLOW_FIRST` first, in its order (a stable sort: within a file, and
    among the other files, the collected order is kept)."""
    rank = {path: i for i, path in enumerate(SLOW_FIRST)}
    items.sort(key=lambda item: rank.get(item.nodeid.split("::")[0], len(rank)))


def pytest_unconfigure(config):
    _uninstall()


@pytest.hookimpl(hookwrapper=True, tryfirst=True)
def pytest_runtest_setup(item):
    _install()              # before any fixture of this test is set up
    yield


@pytest.fixture(autouse=True, scope="session")
def no_outbound_network():
    """Autouse, whole session: refuse non-loopback connections (see the module docstring)."""
    _install()
    yield


@pytest.fixture(autouse=True)
def _network_guard_is_on():
    assert guard_active(), "the no-network guard of tests/conftest.py was removed"
    yield
