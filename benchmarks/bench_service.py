"""Load benchmark of POST /v1/similarity on loopback, beside the in-process library call.

Run: ``.venv/bin/python benchmarks/bench_service.py``. Starts uvicorn on a free
127.0.0.1 port with a temporary data directory, sends a bounded number of requests
(per size: warm-up, then ``--requests`` from ``--clients`` threads with keep-alive
connections), prints throughput, p50/p99 latency and the error count, beside the
median time of ``analyze_deformation`` on the same input in this process (the
work the endpoint does, without HTTP and JSON), and stops the server.
"""

from __future__ import annotations

import argparse
import os
import socket
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import numpy as np
from scipy.spatial.transform import Rotation

from geodesy import analyze_deformation

ROOT = Path(__file__).resolve().parents[1]


def network(n: int, rng: np.random.Generator):
    src = np.array([4.2e6, 2.3e6, 4.2e6]) + rng.normal(scale=5e4, size=(n, 3))
    tgt = (1 + 2e-6) * Rotation.from_rotvec([1e-7, -2e-7, 3e-7]).apply(src) + [0.1, -0.2, 0.05]
    R = Rotation.random(n, random_state=rng).as_matrix()
    cov = R @ (np.array([1.0, 1.0, 9.0])[:, None] * 25e-6 * np.swapaxes(R, 1, 2))
    tgt = tgt + np.einsum("nij,nj->ni", np.linalg.cholesky(cov), rng.standard_normal((n, 3)))
    return src, tgt, cov


def request_body(src, tgt, cov) -> dict:
    def epoch(x):
        return {
            "stations": [
                {"id": f"S{i}", "xyz": x[i].tolist(), "cov": cov[i].tolist()} for i in range(len(x))
            ]
        }

    return {"source": epoch(src), "target": epoch(tgt)}


def start_server(data_dir: Path) -> tuple[subprocess.Popen, str]:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    env = {**os.environ, "GEODESY_DATA_DIR": str(data_dir), "GEODESY_MAX_REQUEST_MB": "64"}
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "uvicorn",
            "--factory",
            "app.main:create_app",
            "--host",
            "127.0.0.1",
            "--port",
            str(port),
            "--log-level",
            "warning",
        ],
        cwd=ROOT,
        env=env,
    )
    url = f"http://127.0.0.1:{port}"
    for _ in range(300):
        try:
            if httpx.get(url + "/readyz", timeout=1).status_code == 200:
                return proc, url
        except httpx.HTTPError:
            time.sleep(0.1)
    proc.kill()
    raise RuntimeError("server did not start")


def run_load(url: str, body: dict, requests: int, clients: int) -> tuple[float, np.ndarray, int]:
    per_client = requests // clients

    def worker(_: int) -> tuple[list[float], int]:
        times, errors = [], 0
        with httpx.Client(base_url=url, timeout=120) as client:
            for _ in range(per_client):
                t0 = time.perf_counter()
                r = client.post("/v1/similarity", json=body)
                times.append(time.perf_counter() - t0)
                errors += r.status_code != 200
        return times, errors

    t0 = time.perf_counter()
    with ThreadPoolExecutor(clients) as pool:
        results = list(pool.map(worker, range(clients)))
    wall = time.perf_counter() - t0
    latencies = np.array([t for ts, _ in results for t in ts])
    return len(latencies) / wall, latencies, sum(e for _, e in results)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--requests", type=int, default=200)
    parser.add_argument("--clients", type=int, default=4)
    opts = parser.parse_args()
    rng = np.random.default_rng(5)
    with tempfile.TemporaryDirectory() as tmp:
        proc, url = start_server(Path(tmp))
        try:
            print(
                f"{'stations':>8} {'requests':>8} {'req/s':>8} {'p50 [ms]':>9} {'p99 [ms]':>9} "
                f"{'errors':>6} {'library [ms]':>13} {'p50/library':>11}"
            )
            for n, count in ((5, opts.requests), (1000, max(opts.clients, opts.requests // 10))):
                src, tgt, cov = network(n, rng)
                body = request_body(src, tgt, cov)
                lib = []
                for _ in range(5 if n > 100 else 50):
                    t0 = time.perf_counter()
                    analyze_deformation(
                        src, tgt, cov, cov, ids=[f"S{i}" for i in range(n)], detection="none"
                    )
                    lib.append(time.perf_counter() - t0)
                run_load(url, body, opts.clients, opts.clients)  # warm-up
                rate, lat, errors = run_load(url, body, count, opts.clients)
                p50, p99 = np.percentile(lat, [50, 99]) * 1e3
                lib_ms = float(np.median(lib)) * 1e3
                print(
                    f"{n:>8} {len(lat):>8} {rate:>8.1f} {p50:>9.1f} {p99:>9.1f} {errors:>6} "
                    f"{lib_ms:>13.2f} {p50 / lib_ms:>11.1f}"
                )
        finally:
            proc.terminate()
            proc.wait(timeout=15)


if __name__ == "__main__":
    main()
