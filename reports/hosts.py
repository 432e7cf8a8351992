"""Which names a local server answers to: the defence of ``vsynth lipsync --live --serve`` and ``vsynth listen
serve`` against DNS rebinding.

A page on another site cannot read a local server's answers (the browser's same-origin rule) unless its own
name comes to point at the server: a domain the attacker controls answers first with its own address, then
with ``127.0.0.1``, and its page's requests reach the local port as same-origin requests to
``evil.example:PORT``. Their ``Host`` header still says ``evil.example:PORT``, so each server answers only the
names it is reached by on purpose (:class:`HostCheck`): the address it is bound to, ``localhost``,
``127.0.0.1`` and ``[::1]``; bound to every interface (``0.0.0.0``), the machine's own names and addresses;
and what ``--allow-host`` adds (a name on a LAN). A browser's ``Origin``, where it sends one, must be one of
the same names with the server's scheme and port; a client that sends none (not a browser) is not refused for
it.
"""

from __future__ import annotations

import ipaddress
import socket

LOCAL = ("localhost", "127.0.0.1", "[::1]")
WILDCARD = ("", "0.0.0.0", "::", "[::]")


def _name(host: str) -> str:
    """A host as a ``Host`` header writes it: lower case, no trailing dot, an IPv6 address in brackets.

    Examples
    --------
    >>> _name("LocalHost."), _name("::1"), _name("[::1]"), _name("10.0.0.5")
    ('localhost', '[::1]', '[::1]', '10.0.0.5')
    """
    h = host.strip().lower().rstrip(".")
    try:
        if ipaddress.ip_address(h.strip("[]")).version == 6:
            return f"[{h.strip('[]')}]"
    except ValueError:
        pass
    return h


def own_names() -> set[str]:
    """This machine's host names and addresses, as far as it knows them without the network."""
    out = set()
    try:
        name = socket.gethostname()
        out |= {name, socket.getfqdn(name)}
        for info in socket.getaddrinfo(name, None):
            out.add(info[4][0])
    except OSError:
        pass
    try:                                           # the address outgoing traffic would leave from (no packet sent)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.connect(("192.0.2.1", 9))
            out.add(s.getsockname()[0])
    except OSError:
        pass
    return {_name(n) for n in out if n}


class HostCheck:
    """The ``Host`` headers and ``Origin`` headers a server on ``host:port`` answers (see the module docstring).

    Parameters
    ----------
    host : str, the address bound ("0.0.0.0" or "" for every interface)
    port : int, the port bound
    allow : names more (``--allow-host``), each a host name or address

    Examples
    --------
    >>> check = HostCheck("127.0.0.1", 8000)
    >>> check.host_ok("localhost:8000"), check.host_ok("evil.example:8000"), check.host_ok("127.0.0.1:8001")
    (True, False, False)
    >>> check.origin_ok(None), check.origin_ok("http://127.0.0.1:8000"), check.origin_ok("https://127.0.0.1:8000")
    (True, True, False)
    """

    def __init__(self, host: str, port: int, allow=()):
        names = set(LOCAL) | {_name(a) for a in allow if a and a.strip()}
        names |= own_names() if _name(host) in WILDCARD else {_name(host)}
        self.port = int(port)
        self.names = frozenset(names)
        self.allowed = frozenset(f"{n}:{self.port}" for n in names) | (self.names if self.port == 80 else set())

    def host_ok(self, header: str | None) -> bool:
        """Whether a request's ``Host`` header names this server (none is refused: HTTP/1.1 requires it)."""
        if not header:
            return False
        h = header.strip().lower()
        name, sep, port = h.rpartition(":") if not h.endswith("]") else (h, "", "")
        return (f"{_name(name)}:{port}" if sep else _name(h)) in self.allowed

    def origin_ok(self, origin: str | None, scheme: str = "http") -> bool:
        """Whether a request's ``Origin`` is this server's page: none (not a browser), or ``scheme://`` one of
        its names and its port."""
        if origin is None:
            return True
        want, sep, rest = origin.strip().partition("://")
        return bool(sep) and want.lower() == scheme and "/" not in rest and self.host_ok(rest)

    def origins(self, scheme: str = "http") -> list:
        """The ``Origin`` values this server accepts, None (no header) first: for ``websockets``' ``origins``."""
        return [None] + sorted(f"{scheme}://{a}" for a in self.allowed)

    def refusal(self, header: str | None) -> str:
        """The one line a refused ``Host`` gets."""
        return (f"this server answers {', '.join(sorted(self.allowed))}, not {header or 'a request without a Host'}"
                f" (a name on a LAN: start it with --allow-host NAME)\n")
