"""Test-suite wide settings: no outbound network.

Every Python socket's ``connect``/``connect_ex`` (and so ``socket.create_connection``, urllib,
requests, asyncio and tornado clients) is refused unless it goes to a loopback address
(127.0.0.0/8, ::1, "localhost") or is an AF_UNIX socket. Loopback stays open because the
suite's own servers use it: nbmake's Jupyter kernels (ZMQ, which uses libzmq's C sockets
anyway), meshcat's bridge (``hrc.scene.LocalServer``) and dask's LocalCluster. Worker processes
forked from the test process inherit the guard. ``NetworkBlocked`` is an ``OSError`` so callers
that handle a missing network see the ordinary failure type, with a message saying why.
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


@pytest.fixture(autouse=True, scope="session")
def no_outbound_network():
    """Autouse, whole session: refuse non-loopback connections (see the module docstring)."""
    mp = pytest.MonkeyPatch()
    mp.setattr(socket.socket, "connect", _connect)
    mp.setattr(socket.socket, "connect_ex", _connect_ex)
    yield
    mp.undo()
