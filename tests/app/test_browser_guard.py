"""Requests a browser is tricked into sending (keys off, the default): another site's page
cannot change state, a rebound host name is refused; programs pass as before."""

from __future__ import annotations

import http.server
import sys
import threading
from pathlib import Path

import httpx
import pytest

from tests.app.conftest import assert_problem, make_client
from tests.app.server import Server

ROOT = Path(__file__).resolve().parents[2]
CSV = b"station,x_m,y_m,z_m,sx_m,sy_m,sz_m,rxy,rxz,ryz\nA,4e6,1e6,4.8e6,0.01,0.01,0.01,0,0,0\n"


def _upload(client, **headers):
    return client.post("/v1/datasets", files=[("files", ("a.csv", CSV))], headers=headers)


def test_cross_site_writes_and_foreign_hosts_are_refused(tmp_path: Path) -> None:
    with make_client(tmp_path, load_samples=False) as c:
        assert_problem(_upload(c, Origin="http://evil.example"), 403, "cross-site request")
        assert_problem(_upload(c, **{"Sec-Fetch-Site": "cross-site"}), 403, "cross-site")
        assert _upload(c, Origin="http://127.0.0.1").status_code == 201  # its own pages
        assert _upload(c).status_code == 201  # a program: no Origin
        assert c.get("/v1/datasets", headers={"Origin": "http://evil.example"}).status_code == 200
        r = c.get("/v1/datasets", headers={"Host": "evil.example:8000"})  # DNS rebinding
        assert_problem(r, 400, "'evil.example:8000' is not one this service answers to")
        assert len(c.get("/v1/datasets").json()) == 2
    settings = {"allowed_origins": "https://dash.example.org", "allowed_hosts": "*"}
    with make_client(tmp_path / "open", load_samples=False, **settings) as c:
        assert _upload(c, Origin="https://dash.example.org").status_code == 201
        assert c.get("/v1/datasets", headers={"Host": "any.example"}).status_code == 200


@pytest.mark.slow
def test_a_page_on_another_origin_cannot_upload(tmp_path: Path, chromium: str) -> None:
    """In Chromium: a page served from another loopback port (another origin) POSTs a
    dataset with a no-cors fetch, as an attack page would; nothing is stored."""
    sys.path.insert(0, str(ROOT / "tools"))
    from screenshot_dashboard import page_check

    server = Server(tmp_path / "var")
    page = (
        "<!DOCTYPE html><html><body><script>"
        "const form = new FormData();"
        f"form.append('files', new Blob([{CSV.decode()!r}]), 'a.csv');"
        f"fetch('{server.url}/v1/datasets', {{method: 'POST', mode: 'no-cors', body: form}})"
        ".then(() => 'sent', e => String(e))"
        ".then(r => { document.body.dataset.check = JSON.stringify({status: 'ok', fetch: r}); });"
        "</script></body></html>"
    ).encode()

    class Attacker(http.server.BaseHTTPRequestHandler):
        def do_GET(self) -> None:
            self.send_response(200)
            self.send_header("Content-Type", "text/html")
            self.send_header("Content-Length", str(len(page)))
            self.end_headers()
            self.wfile.write(page)

        def log_message(self, *args) -> None:
            pass

    attacker = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Attacker)
    threading.Thread(target=attacker.serve_forever, daemon=True).start()
    try:
        before = httpx.get(server.url + "/v1/datasets").json()
        check = page_check(f"http://127.0.0.1:{attacker.server_address[1]}/", 800, 600)
        assert check == {"status": "ok", "fetch": "sent"}  # the browser sent it
        assert httpx.get(server.url + "/v1/datasets").json() == before  # and nothing came of it
        assert "POST /v1/datasets 403" in server.log.read_text()  # refused, not missed
    finally:
        attacker.shutdown()
        attacker.server_close()
        server.stop()
