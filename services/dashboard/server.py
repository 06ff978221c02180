"""The dashboard's HTTP server: the page and a small JSON API, standard library only.

    GET  /                the page (page.html)
    GET  /api/config      commands, key repeat and hold times
    GET  /api/state       LiveView.snapshot() plus what the hand tutor holds
    GET  /api/learners    every live learner's stats, relevance and ambiguity (queries)
    POST /api/hand        {"command": "forward"} holds a command (repeat it to keep it),
                          {"release": "wheels" | "door" | "all"} lets go
    POST /api/tutor-mode  {"mode": "silent" | "demonstrate" | "corrective"}: the virtual
                          tutor's mode (silent while a person teaches)

A bad request (not JSON, an unknown command or field, over MAX_BODY bytes) is answered
400 or 413 with {"error": ...}, counted in `rejected` and logged; nothing is sent.
"""

from __future__ import annotations

import json
import logging
import threading
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

from pydantic import ValidationError

from schemas.base import MessageError
from schemas.keyspace import key
from schemas.run import TutorControl
from services.common.bus import QueryRejected
from services.common.messaging import Rejections, query_typed
from services.dashboard.hand import COMMANDS, HOLD_S, REPEAT_S, HandTutor, UnknownCommand
from services.dashboard.live import LiveView

log = logging.getLogger(__name__)
PAGE = Path(__file__).with_name("page.html")
MAX_BODY = 4096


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
        self.rejections = Rejections(log)

    def state(self) -> dict:
        return {**self.live.snapshot(), "held": self.hand.held(), "sent": self.hand.sent,
                "bad_requests": self.rejections.count.value}

    def config(self) -> dict:
        return {"commands": list(COMMANDS), "repeat_s": REPEAT_S, "hold_s": HOLD_S,
                "prefix": self.prefix}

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
            replies = query_typed(self.bus, key("run/tutor", self.prefix), control,
                                  timeout=2.0, prefix=self.prefix)
        except (QueryRejected, MessageError) as err:
            raise BadRequest(f"the tutor refused: {err}") from None
        if not replies:
            raise BadRequest("no virtual tutor answered", HTTPStatus.SERVICE_UNAVAILABLE)
        return replies[0].model_dump()

    def close(self) -> None:
        self.hand.close()
        self.live.close()


def _handler(dashboard: Dashboard) -> type[BaseHTTPRequestHandler]:
    class Handler(BaseHTTPRequestHandler):
        server_version = "alex-dashboard"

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
            self._send(status, json.dumps(value).encode(), "application/json")

        def _refuse(self, err: BadRequest) -> None:
            dashboard.rejections.reject(self.path, err)
            self._json({"error": str(err)}, err.status)

        def do_GET(self) -> None:  # noqa: N802 - the http.server API
            routes = {"/api/state": dashboard.state, "/api/config": dashboard.config,
                      "/api/learners": dashboard.live.learners}
            if self.path in ("/", "/index.html"):
                self._send(HTTPStatus.OK, PAGE.read_bytes(), "text/html; charset=utf-8")
            elif self.path in routes:
                self._json(routes[self.path]())
            else:
                self._json({"error": f"no such page: {self.path}"}, HTTPStatus.NOT_FOUND)

        def do_POST(self) -> None:  # noqa: N802
            routes = {"/api/hand": dashboard.hand_request, "/api/tutor-mode": dashboard.tutor_mode}
            if self.path not in routes:
                self._json({"error": f"no such endpoint: {self.path}"}, HTTPStatus.NOT_FOUND)
                return
            try:
                self._json(routes[self.path](self._body()))
            except BadRequest as err:
                self._refuse(err)

        def _body(self) -> dict:
            try:
                length = int(self.headers.get("Content-Length") or 0)
            except ValueError:
                raise BadRequest("bad Content-Length") from None
            if length > MAX_BODY:
                self.close_connection = True  # the unread body must not be parsed as a request
                raise BadRequest(f"body over {MAX_BODY} bytes", HTTPStatus.REQUEST_ENTITY_TOO_LARGE)
            try:
                body = json.loads(self.rfile.read(length) or b"null")
            except (json.JSONDecodeError, UnicodeDecodeError) as err:
                raise BadRequest(f"not JSON: {err}") from None
            if not isinstance(body, dict):
                raise BadRequest("expected a JSON object")
            return body

    return Handler


class DashboardServer:
    """`Dashboard` behind a threading HTTP server on (host, port); port 0 picks one."""

    def __init__(self, bus, prefix: str = "alex", host: str = "127.0.0.1",
                 port: int = 8088) -> None:
        self.dashboard = Dashboard(bus, prefix)
        self.httpd = ThreadingHTTPServer((host, port), _handler(self.dashboard))
        self.httpd.daemon_threads = True
        self._thread: threading.Thread | None = None
        self._token = None

    @property
    def url(self) -> str:
        host, port = self.httpd.server_address[:2]
        return f"http://{host}:{port}"

    def start(self) -> DashboardServer:
        self.dashboard.hand.start()
        self.dashboard.live.fetch_layout()
        self._thread = threading.Thread(target=self.httpd.serve_forever, args=(0.1,),
                                        name="dashboard-http", daemon=True)
        self._thread.start()
        self._token = self.dashboard.bus.declare_token(key("service/{service}",
                                                           self.dashboard.prefix,
                                                           service="dashboard"))
        return self

    def close(self) -> None:
        if self._token is not None:
            self._token.close()
        self.httpd.shutdown()
        self.httpd.server_close()
        self.dashboard.close()

    def __enter__(self) -> DashboardServer:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.close()
