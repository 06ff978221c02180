"""The dashboard's HTTP server: the page and a small JSON API, standard library only.

    GET  /                the page (page.html)
    GET  /api/config      commands, key repeat and hold times
    GET  /api/state       LiveView.snapshot() plus what the hand tutor holds
    GET  /api/events      Server-Sent Events: `state` (as /api/state) every PUSH_S, and
                          `learners` (the learner panel: rows with their age and
                          staleness, learners.py) after each round of learner queries
    GET  /api/learners    every live learner's stats, relevance and ambiguity (queries)
    GET  /api/history[?seconds=N]  each signal's values of the last N seconds (300, at
                          most live.HISTORY_S) as [seconds ago, value]
    GET  /api/camera.png  the rover camera's latest frame (404 without a camera)
    GET  /api/agents/<effector>[?top=N&order=valid|utility|newest]  that learner's first N
                          agents (12) in that order (the most often valid first) with their
                          bounds, and the agent behind its last action
    POST /api/hand        {"command": "forward"} holds a command (repeat it to keep it),
                          {"release": "wheels" | "door" | "all"} lets go
    POST /api/tutor-mode  {"mode": "silent" | "demonstrate" | "corrective"}: the virtual
                          tutor's mode (silent while a person teaches)

A bad request (not JSON, an unknown command or field, over MAX_BODY bytes) is answered
400 or 413 with {"error": ...}, counted in `bad_requests` and logged; nothing is sent.
The counts are on the bus too: `alex/run/dashboard/stats` (DashboardStats).
Commands are accepted only as JSON from this server's own origin (415, 403), and only
requests addressed to a name the server answers to (403): another site open in the
same browser cannot drive the rover.
"""

from __future__ import annotations

import json
import logging
import threading
from collections.abc import Callable
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import parse_qs

from pydantic import ValidationError

from alex_platform.bus import QueryRejected
from alex_platform.messaging import Rejections, query_typed
from schemas.base import MessageError
from schemas.keyspace import encode, key
from schemas.run import DashboardStats, TutorControl
from services.dashboard.hand_tutor import HOLD_S, REPEAT_S, HandTutor, UnknownCommand
from services.dashboard.learners import LearnerPanel
from services.dashboard.live import HISTORY_S, LiveView
from services.dashboard.queries import AGENTS_SHOWN, LearnerQueries, UnreadableReply
from services.tutor.human import COMMANDS

log = logging.getLogger(__name__)
PAGE = Path(__file__).with_name("page.html")
MAX_BODY = 4096
PUSH_S = 0.2  # the state pushed to each page this often


class BadRequest(ValueError):
    def __init__(self, message: str, status: HTTPStatus = HTTPStatus.BAD_REQUEST) -> None:
        super().__init__(message)
        self.status = status


class Dashboard:
    """The live view, the hand tutor and the request rules, without HTTP."""

    def __init__(self, bus, prefix: str = "alex") -> None:
        self.bus, self.prefix = bus, prefix
        self.live = LiveView(bus, prefix)
        self.hand = HandTutor(bus, prefix)
        self.queries = LearnerQueries(bus, prefix, self.live.rejections, self.live.last_action)
        self.learners = LearnerPanel(self.queries, self.live.live_learners)
        self.rejections = Rejections(log)
        self.closing = threading.Event()
        self._stats = bus.declare_queryable(
            key("run/dashboard/stats", prefix), lambda _k, _p: encode(self.stats())
        )

    def stats(self) -> DashboardStats:
        """What `alex/run/dashboard/stats` answers: what was refused, on the bus and over
        HTTP, and how often the layout was asked for."""
        return DashboardStats(
            rejected=self.live.rejections.count.value,
            bad_requests=self.rejections.count.value,
            callback_errors=self.bus.callback_errors,
            layout_queries=self.live.layout_queries,
        )

    def state(self) -> dict:
        return {
            **self.live.snapshot(),
            "held": self.hand.held(),
            "sent": self.hand.sent,
            "bad_requests": self.rejections.count.value,
        }

    def config(self) -> dict:
        return {
            "commands": list(COMMANDS),
            "repeat_s": REPEAT_S,
            "hold_s": HOLD_S,
            "prefix": self.prefix,
            "push_s": PUSH_S,
            "history_s": HISTORY_S,
        }

    def stream(self, write: Callable[[bytes], object]) -> None:
        """Push events through `write` until the dashboard closes or `write` fails (the
        page went away: OSError)."""

        def event(name: str, value) -> None:
            write(f"event: {name}\ndata: {json.dumps(value, allow_nan=False)}\n\n".encode())

        self.learners.watch()
        try:
            told = -1
            while not self.closing.is_set():
                event("state", self.state())
                panel = self.learners.view()
                if panel["rounds"] != told:
                    told = panel["rounds"]
                    event("learners", panel)
                self.closing.wait(PUSH_S)
        finally:
            self.learners.unwatch()

    def history(self, query: str) -> dict:
        """`/api/history?seconds=N`: each signal's kept values of the last N seconds."""
        try:
            params = parse_qs(query, keep_blank_values=True, strict_parsing=bool(query))
        except ValueError:
            raise BadRequest(f"not a query: {query!r}") from None
        if set(params) - {"seconds"} or len(params.get("seconds", [""])) > 1:
            raise BadRequest(f"expected ?seconds=N once, got {query!r}")
        seconds = params.get("seconds", ["300"])[0]
        if not seconds.isdigit() or not 1 <= int(seconds) <= HISTORY_S:
            raise BadRequest(f"seconds: 1..{HISTORY_S:.0f}, got {seconds!r}")
        return {"seconds": int(seconds), "signals": self.live.history(int(seconds))}

    def hand_request(self, body: dict) -> dict:
        if set(body) == {"command"}:
            try:
                self.hand.press(body["command"])
            except (UnknownCommand, TypeError) as err:
                raise BadRequest(str(err)) from None
        elif set(body) == {"release"} and body["release"] in ("wheels", "door", "all"):
            self.hand.release(None if body["release"] == "all" else body["release"])
        else:
            raise BadRequest('expected {"command": NAME} or {"release": "wheels"|"door"|"all"}')
        return {"held": self.hand.held()}

    def tutor_mode(self, body: dict) -> dict:
        try:
            control = TutorControl.model_validate(body)
        except ValidationError as err:
            raise BadRequest(f"tutor mode: {err.errors()[0]['msg']}") from None
        try:
            replies = query_typed(
                self.bus, key("run/tutor", self.prefix), control, timeout=2.0, prefix=self.prefix
            )
        except (QueryRejected, MessageError) as err:
            raise BadRequest(f"the tutor refused: {err}") from None
        if not replies:
            raise BadRequest("no virtual tutor answered", HTTPStatus.SERVICE_UNAVAILABLE)
        self.live.tutor_status(replies[0])  # shown at once, not at the next world tick
        return replies[0].model_dump()

    def agents(self, tail: str) -> dict:
        """`/api/agents/<tail>`: an effector's name, then optionally `?top=N&order=NAME`."""
        effector, _, query = tail.partition("?")
        try:
            params = parse_qs(query, keep_blank_values=True, strict_parsing=bool(query))
        except ValueError:
            raise BadRequest(f"not a query: {query!r}") from None
        unknown = set(params) - {"top", "order"}
        if unknown or any(len(v) > 1 for v in params.values()):
            raise BadRequest(f"expected ?top=N&order=NAME once each, got {query!r}")
        top = params.get("top", [str(AGENTS_SHOWN)])[0]
        if not top.isdigit():
            raise BadRequest(f"top: a number of agents, got {top!r}")
        order = params.get("order", ["valid"])[0]
        try:
            reply = self.queries.agents(effector, top=int(top), order=order)
        except UnreadableReply as err:
            raise BadRequest(str(err), HTTPStatus.BAD_GATEWAY) from None
        except ValueError as err:
            raise BadRequest(str(err)) from None
        if reply is None:
            raise BadRequest(f"no learner {effector!r} answered", HTTPStatus.NOT_FOUND)
        return reply

    def close(self) -> None:
        self.closing.set()
        self._stats.close()
        self.learners.close()
        self.hand.close()
        self.live.close()


def _hostname(host_header: str) -> str:
    """'127.0.0.1:8088' -> '127.0.0.1', '[::1]:8088' -> '[::1]', 'localhost' -> 'localhost'."""
    if host_header.startswith("["):
        return host_header.split("]", 1)[0] + "]"
    return host_header.rsplit(":", 1)[0] if ":" in host_header else host_header


def _handler(dashboard: Dashboard, allowed_hosts: frozenset[str]) -> type[BaseHTTPRequestHandler]:
    class Handler(BaseHTTPRequestHandler):
        server_version = "alex-dashboard"
        timeout = 5.0  # a client that stops mid-request frees its thread

        def log_message(self, fmt: str, *args) -> None:
            log.debug("%s " + fmt, self.address_string(), *args)

        def _send(self, status: HTTPStatus, body: bytes, ctype: str) -> None:
            self.send_response(status)
            self.send_header("Content-Type", ctype)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            self.wfile.write(body)

        def _json(self, value, status: HTTPStatus = HTTPStatus.OK) -> None:
            # no NaN on the wire (the browser's JSON.parse refuses it): a 500, logged
            self._send(status, json.dumps(value, allow_nan=False).encode(), "application/json")

        def _refuse(self, err: BadRequest) -> None:
            if err.status < 500:  # the client's fault, not a learner's or a tutor's absence
                dashboard.rejections.reject(self.path, err)
            self._json({"error": str(err)}, err.status)

        def send_error(self, code, message=None, explain=None) -> None:
            """http.server's own refusals (a malformed request line, an unknown method)
            answered as ours: JSON, and counted."""
            dashboard.rejections.reject(getattr(self, "path", "?"), ValueError(message or code))
            self.close_connection = True
            try:
                self._json({"error": message or HTTPStatus(code).phrase}, HTTPStatus(code))
            except OSError:
                pass

        def _answer(self, respond) -> None:
            """Run `respond`; a refusal is a 4xx, anything unexpected a 500 (logged), and a
            client that went away is nobody's error."""
            try:
                self._check_host()
                respond()
            except BadRequest as err:
                self._refuse(err)
            except (BrokenPipeError, ConnectionResetError):
                self.close_connection = True
            except Exception:
                log.exception("dashboard: %s %s failed", self.command, self.path)
                self.close_connection = True
                try:
                    self._json({"error": "internal error"}, HTTPStatus.INTERNAL_SERVER_ERROR)
                except OSError:
                    pass

        def _check_host(self) -> None:
            """Only requests addressed to this server by a name it answers to (a page
            elsewhere cannot use DNS rebinding to reach it)."""
            host = _hostname(self.headers.get("Host", ""))
            if host not in allowed_hosts:
                raise BadRequest(
                    f"host {host!r} is not served here (ALEX_DASHBOARD_HOSTS)", HTTPStatus.FORBIDDEN
                )

        def do_GET(self) -> None:  # noqa: N802 - the http.server API
            self._answer(self._get)

        def do_POST(self) -> None:  # noqa: N802
            self._answer(self._post)

        def _get(self) -> None:
            routes = {
                "/api/state": dashboard.state,
                "/api/config": dashboard.config,
                "/api/learners": dashboard.queries.learners,
            }
            if self.path in ("/", "/index.html"):
                self._send(HTTPStatus.OK, PAGE.read_bytes(), "text/html; charset=utf-8")
            elif self.path.split("?")[0] == "/api/camera.png":
                png = dashboard.live.camera_png()
                if png is None:
                    self._json({"error": "no camera frame"}, HTTPStatus.NOT_FOUND)
                else:
                    self._send(HTTPStatus.OK, png, "image/png")
            elif self.path == "/api/events":
                self._events()
            elif self.path.split("?")[0] == "/api/history":
                self._json(dashboard.history(self.path.partition("?")[2]))
            elif self.path.startswith("/api/agents/"):
                self._json(dashboard.agents(self.path[len("/api/agents/") :]))
            elif self.path in routes:
                self._json(routes[self.path]())
            else:
                self._json({"error": f"no such page: {self.path}"}, HTTPStatus.NOT_FOUND)

        def _events(self) -> None:
            self.send_response(HTTPStatus.OK)
            self.send_header("Content-Type", "text/event-stream")
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            self.close_connection = True

            def write(data: bytes) -> None:
                self.wfile.write(data)
                self.wfile.flush()

            try:
                dashboard.stream(write)
            except OSError:  # the page went away, or stopped reading for `timeout`
                pass

        def _post(self) -> None:
            routes = {"/api/hand": dashboard.hand_request, "/api/tutor-mode": dashboard.tutor_mode}
            if self.path not in routes:
                self._json({"error": f"no such endpoint: {self.path}"}, HTTPStatus.NOT_FOUND)
                return
            self._check_same_origin()
            self._json(routes[self.path](self._body()))

        def _check_same_origin(self) -> None:
            """A command comes from this page only: JSON (a form or a plain-text post from
            another site cannot send that without a preflight, which is never granted) and,
            when the browser names its origin, this server's."""
            ctype = self.headers.get("Content-Type", "").split(";")[0].strip().lower()
            if ctype != "application/json":
                raise BadRequest(
                    "commands are JSON (Content-Type: application/json)",
                    HTTPStatus.UNSUPPORTED_MEDIA_TYPE,
                )
            origin = self.headers.get("Origin")
            if origin is not None and origin != f"http://{self.headers.get('Host', '')}":
                raise BadRequest(f"origin {origin!r} may not send commands", HTTPStatus.FORBIDDEN)

        def _body(self) -> dict:
            try:
                length = int(self.headers.get("Content-Length") or 0)
            except ValueError:
                length = -1
            if length < 0:
                self.close_connection = True
                raise BadRequest("bad Content-Length")
            if length > MAX_BODY:
                self.close_connection = True  # the unread body must not be parsed as a request
                raise BadRequest(f"body over {MAX_BODY} bytes", HTTPStatus.REQUEST_ENTITY_TOO_LARGE)
            try:
                body = json.loads(self.rfile.read(length) or b"null")
            except (json.JSONDecodeError, UnicodeDecodeError, RecursionError) as err:
                raise BadRequest(f"not JSON: {type(err).__name__}: {err}"[:200]) from None
            if not isinstance(body, dict):
                raise BadRequest("expected a JSON object")
            return body

    return Handler


LOOPBACK_NAMES = frozenset({"127.0.0.1", "localhost", "[::1]"})


class DashboardServer:
    """`Dashboard` behind a threading HTTP server on (host, port); port 0 picks one.
    It answers requests addressed to a loopback name, to `host`, or to one of `hosts`
    (the names it is reached by when it listens beyond loopback). `beat`, if given, is
    called on every turn of the server's loop (at least every 0.1 s): a server that is
    stuck stops calling it (alex_platform/heartbeat.py)."""

    def __init__(
        self,
        bus,
        prefix: str = "alex",
        host: str = "127.0.0.1",
        port: int = 8088,
        hosts: tuple[str, ...] = (),
        beat: Callable[[], object] | None = None,
    ) -> None:
        allowed = frozenset({*LOOPBACK_NAMES, host, *hosts})
        self.httpd = ThreadingHTTPServer((host, port), None)  # bind first: a busy port fails
        try:  # before anything subscribes
            self.dashboard = Dashboard(bus, prefix)
        except BaseException:
            self.httpd.server_close()
            raise
        self.httpd.RequestHandlerClass = _handler(self.dashboard, allowed)
        self.httpd.daemon_threads = True
        if beat is not None:
            self.httpd.service_actions = beat  # type: ignore[method-assign]  # its loop's hook
        self._thread: threading.Thread | None = None
        self._token = None

    @property
    def url(self) -> str:
        host, port = self.httpd.server_address[:2]
        return f"http://{host}:{port}"

    def start(self) -> DashboardServer:
        self.dashboard.hand.start()
        self.dashboard.live.fetch_layout()
        self._thread = threading.Thread(
            target=self.httpd.serve_forever, args=(0.1,), name="dashboard-http", daemon=True
        )
        self._thread.start()
        self._token = self.dashboard.bus.declare_token(
            key("service/{service}", self.dashboard.prefix, service="dashboard")
        )
        return self

    def close(self) -> None:
        self.dashboard.closing.set()  # the event streams end first
        if self._token is not None:
            self._token.close()
        if self._thread is not None:
            self.httpd.shutdown()  # (waits for serve_forever: only when it was started)
        self.httpd.server_close()
        self.dashboard.close()

    def __enter__(self) -> DashboardServer:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.close()
