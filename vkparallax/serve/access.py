"""Who may use the server: binding rules, the token, and the checks on each request.

- The default address is 127.0.0.1: only this machine (and SSH tunnels into it) can reach
  it. Any other `--host` prints a warning and, unless `--token` is given, makes a random
  token that the printed URL carries.
- With a token, the page (`/`) and the WebSocket (`/ws`) answer 403 unless `?token=` matches
  (compared in constant time). The static files are the same for everyone and carry nothing
  secret.
- Without a token the server is loopback-only, and then a request whose Host is not a
  loopback name is refused (DNS rebinding: a web page that makes its own name resolve to
  127.0.0.1 must not reach the lab).
- A WebSocket whose Origin is another site than the page's is refused (cross-site WebSocket
  hijacking: any page the user visits could otherwise connect to localhost). Same site
  means the same scheme, host and port: https://localhost:PORT is not this http page."""

from __future__ import annotations

import hmac
import ipaddress
import secrets
import socket
from dataclasses import dataclass
from typing import TYPE_CHECKING

from yarl import URL

if TYPE_CHECKING:
    from aiohttp import web

LOOPBACK_NAMES = frozenset({"localhost", "localhost.localdomain", "ip6-localhost", "ip6-loopback"})
TOKEN_BYTES = 16


def is_loopback(host: str) -> bool:
    """True for names and addresses of this machine only (localhost, 127.0.0.0/8, ::1)."""
    h = host.strip().strip("[]").lower()
    if h in LOOPBACK_NAMES or h.endswith(".localhost"):
        return True
    try:
        return ipaddress.ip_address(h).is_loopback
    except ValueError:
        return False


@dataclass(frozen=True)
class Access:
    """The token (None: none required) and whether the server listens beyond loopback."""

    token: str | None
    public: bool

    def refuse(self, request: web.Request, *, websocket: bool = False) -> str | None:
        """Why `request` (an aiohttp Request) is refused, or None to serve it."""
        url = request.url
        if self.token is not None:
            given = url.query.get("token", "")
            if not hmac.compare_digest(given.encode(), self.token.encode()):
                return (
                    "403: this server needs its token: open the URL `vkparallax serve` printed "
                    "(it ends in ?token=...)"
                )
        elif not is_loopback(url.host or ""):
            return (
                f"403: host {url.host!r} refused: this server answers to localhost only "
                "(open http://localhost:PORT/, or start it with --token)"
            )
        if websocket:
            origin = request.headers.get("Origin")
            if origin is not None and not _same_origin(origin, url):
                return f"403: WebSocket from another site ({origin[:80]}) refused"
        return None


def _same_origin(origin: str, url: URL) -> bool:
    try:
        o = URL(origin)
    except ValueError:
        return False
    return (
        o.scheme.lower() == url.scheme.lower()
        and (o.host or "").lower() == (url.host or "").lower()
        and o.port == url.port
    )


def plan(host: str, token: str | None) -> tuple[Access, str | None]:
    """The access rules for `--host` / `--token`, and the warning to print (None: none)."""
    public = not is_loopback(host)
    if public and token is None:
        token = secrets.token_urlsafe(TOKEN_BYTES)
    warning = None
    if public:
        warning = (
            f"warning: listening on {host or 'every address'}, reachable from other machines; "
            "only the URL with the token opens the page. The traffic is plain HTTP: over a "
            "network you do not trust, keep the default 127.0.0.1 and use an SSH tunnel"
        )
    return Access(token, public), warning


def page_url(host: str, port: int, token: str | None) -> str:
    """The URL to print: the bound address (this machine's name for a wildcard bind)."""
    h = host
    if h in ("", "0.0.0.0", "::"):
        h = socket.gethostname()
    if ":" in h and not h.startswith("["):
        h = f"[{h}]"
    url = f"http://{h}:{port}/"
    return url + (f"?token={token}" if token else "")
