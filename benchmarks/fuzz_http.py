"""Hypothesis-made HTTP requests for the dashboard's API, sent as raw bytes on a socket.

Requests: any method (and garbage for one), the API's paths and random ones, a Host
the server answers to or not, a JSON content type or another, an Origin or none, a body
of JSON of any shape, the valid commands with one field wrong, random bytes, and a
Content-Length that is right, missing, negative, not a number or over the limit; and,
for some, the whole request as random bytes.
"""

from __future__ import annotations

import socket
from collections import Counter
from dataclasses import dataclass, field

from hypothesis import strategies as st

from benchmarks.fuzz_payloads import json_values, mutated

PATHS = (
    "/",
    "/index.html",
    "/api/config",
    "/api/state",
    "/api/learners",
    "/api/camera.png",
    "/api/agents/left-wheel",
    "/api/agents/left-wheel?top=3&order=utility",
    "/api/agents/../../etc/passwd",
    "/api/hand",
    "/api/tutor-mode",
)
METHODS = ("GET", "POST", "PUT", "DELETE", "HEAD", "OPTIONS", "PATCH")
# refusals the dashboard counts in bad_requests (its own and http.server's), and the
# statuses that may be counted (a 404 of an unknown page is not, one of a learner that
# did not answer is; 0, no status line, is http.server's answer to a request line of
# HTTP/0.9's shape, a refusal with no headers, or nothing for bytes that are no request)
COUNTED = frozenset({400, 403, 413, 414, 415, 431, 501, 505})
MAYBE_COUNTED = frozenset({404, 0})


def requests(port: int) -> st.SearchStrategy[bytes]:
    host = f"127.0.0.1:{port}"
    bodies = st.one_of(
        json_values(),
        mutated({"command": "forward"}),
        mutated({"release": "all"}),
        mutated({"mode": "demonstrate"}),
        st.binary(max_size=128),
        st.just(b"x" * 5000),
    )
    paths = st.one_of(
        st.sampled_from(PATHS),
        st.text(max_size=40).map(lambda t: "/api/" + t),
        st.builds(lambda e, q: f"/api/agents/{e}?{q}", st.text(max_size=12), st.text(max_size=20)),
    )

    def build(method, path, host_header, ctype, origin, body, length) -> bytes:
        lines = [f"{method} {path} HTTP/1.1", f"Host: {host_header}"]
        if ctype is not None:
            lines.append(f"Content-Type: {ctype}")
        if origin is not None:
            lines.append(f"Origin: {origin}")
        if length == "right":
            lines.append(f"Content-Length: {len(body)}")
        elif length is not None:
            lines.append(f"Content-Length: {length}")
        lines.append("Connection: close")
        head = "\r\n".join(lines).encode("utf-8", "replace")
        return head + b"\r\n\r\n" + body

    return st.one_of(
        st.builds(
            build,
            st.one_of(st.sampled_from(METHODS), st.text(min_size=1, max_size=8)),
            paths,
            st.sampled_from((host, "localhost", "evil.example", "", "127.0.0.1:1")),
            st.sampled_from(("application/json", "text/plain", "application/json; x=y", None)),
            st.sampled_from((None, f"http://{host}", "http://evil.example")),
            bodies,
            st.sampled_from(("right", "right", None, "-1", "abc", "99999999", "0")),
        ),
        st.binary(max_size=512),
    )


@dataclass
class HttpOutcome:
    statuses: Counter = field(default_factory=Counter)  # status -> count; 0: no status line

    @property
    def counted_min(self) -> int:
        return sum(n for s, n in self.statuses.items() if s in COUNTED)

    @property
    def counted_max(self) -> int:
        return self.counted_min + sum(n for s, n in self.statuses.items() if s in MAYBE_COUNTED)

    @property
    def server_errors(self) -> int:
        return sum(n for s, n in self.statuses.items() if s == 500)


def send(port: int, request: bytes, timeout: float = 8.0) -> int:
    """The status of the dashboard's answer to `request`; 0 when it answered nothing
    a status could be read from (it may drop a request that is not HTTP at all)."""
    with socket.create_connection(("127.0.0.1", port), timeout=timeout) as sock:
        try:
            sock.sendall(request)
            sock.shutdown(socket.SHUT_WR)
        except OSError:
            pass
        data = b""
        try:
            while len(data) < 64:
                chunk = sock.recv(4096)
                if not chunk:
                    break
                data += chunk
        except OSError:
            pass
    parts = data.split(b" ", 2)
    if len(parts) >= 2 and parts[0].startswith(b"HTTP/") and parts[1].isdigit():
        return int(parts[1])
    return 0
