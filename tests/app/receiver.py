"""A webhook receiver on loopback for the tests: records every POST, answers each with a
status (the first ``fail`` with ``fail_status``, and a Location when given), after
``delay_s`` when it is to be slow."""

from __future__ import annotations

import http.server
import json
import threading
import time


class Receiver:
    """An HTTP server on 127.0.0.1 that records POSTed JSON (``received``) and the
    headers and raw body of each POST (``raw``); it answers ``fail_status`` to the first
    ``fail`` of them, 200 after."""

    def __init__(
        self, fail: int = 0, *, fail_status: int = 500, location: str = "", delay_s: float = 0.0
    ) -> None:
        self.received: list[dict] = []
        self.raw: list[tuple[dict[str, str], bytes]] = []
        received, raw, state = self.received, self.raw, {"left": fail}

        class Handler(http.server.BaseHTTPRequestHandler):
            def do_POST(self) -> None:
                body = self.rfile.read(int(self.headers["Content-Length"]))
                received.append(json.loads(body))
                raw.append((dict(self.headers), body))
                time.sleep(delay_s)
                status = fail_status if state["left"] > 0 else 200
                state["left"] -= 1
                self.send_response(status)
                if location:
                    self.send_header("Location", location)
                self.send_header("Content-Length", "0")
                self.end_headers()

            def log_message(self, *args) -> None:
                pass

        self.server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.server.server_address[1]}/hook"
        threading.Thread(target=self.server.serve_forever, daemon=True).start()

    def close(self) -> None:
        self.server.shutdown()
        self.server.server_close()
