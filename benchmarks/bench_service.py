"""Load benchmark of the service on loopback, beside the in-process library call.

Run: ``.venv/bin/python benchmarks/bench_service.py [--workers 2]``. Starts ``python -m
app`` on a free 127.0.0.1 port with a temporary data directory (SQLite), then

1. ``POST /v1/similarity``: per network size and client count (1, 8, 32 threads with
   keep-alive connections), a bounded number of requests after a warm-up; prints
   throughput, p50/p99 latency and the error count, beside the median time of
   ``analyze_deformation`` on the same input in this process (the work the endpoint
   does, without HTTP and JSON);
2. ``GET /healthz`` latency, idle and while a 20,000-station analysis job and a
   2,000-epoch batch job run (sampled every 50 ms), and how long the jobs took;

and stops the server.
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


def start_server(
    data_dir: Path, workers: int, *, database_url: str | None = None, root: Path = ROOT
) -> tuple[subprocess.Popen, str]:
    """``python -m app`` of the checkout ``root`` on a free loopback port (SQLite in
    ``data_dir``, or ``database_url``); returns the process and its URL once ready."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    env = {
        **os.environ,
        "GEODESY_DATA_DIR": str(data_dir),
        "GEODESY_MAX_REQUEST_MB": "64",
        "GEODESY_PORT": str(port),
        "GEODESY_WORKERS": str(workers),
        "GEODESY_LOG_LEVEL": "WARNING",
    }
    if database_url is not None:
        env["GEODESY_DATABASE_URL"] = database_url
    # the checkout's own packages first (another checkout times its own code)
    env["PYTHONPATH"] = str(root)
    proc = subprocess.Popen([sys.executable, "-m", "app"], cwd=root, env=env)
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


def similarity_load(url: str, requests: int, rng: np.random.Generator) -> None:
    print(
        f"{'stations':>8} {'clients':>7} {'requests':>8} {'req/s':>8} {'p50 [ms]':>9} "
        f"{'p99 [ms]':>9} {'errors':>6} {'library [ms]':>13} {'p50/library':>11}"
    )
    for n, count in ((5, requests), (1000, max(32, requests // 10))):
        src, tgt, cov = network(n, rng)
        body = request_body(src, tgt, cov)
        lib = []
        for _ in range(5 if n > 100 else 50):
            t0 = time.perf_counter()
            analyze_deformation(
                src, tgt, cov, cov, ids=[f"S{i}" for i in range(n)], detection="none"
            )
            lib.append(time.perf_counter() - t0)
        lib_ms = float(np.median(lib)) * 1e3
        for clients in (1, 8, 32):
            run_load(url, body, clients, clients)  # warm-up: one request per connection
            rate, lat, errors = run_load(url, body, max(count, clients), clients)
            p50, p99 = np.percentile(lat, [50, 99]) * 1e3
            print(
                f"{n:>8} {clients:>7} {len(lat):>8} {rate:>8.1f} {p50:>9.1f} {p99:>9.1f} "
                f"{errors:>6} {lib_ms:>13.2f} {p50 / lib_ms:>11.1f}"
            )


def healthz_latency(url: str, seconds: float) -> np.ndarray:
    """GET /healthz every 50 ms for ``seconds`` (new connection each time, as a probe does)."""
    out = []
    stop = time.monotonic() + seconds
    while time.monotonic() < stop:
        t0 = time.perf_counter()
        httpx.get(url + "/healthz", timeout=30).raise_for_status()
        out.append(time.perf_counter() - t0)
        time.sleep(0.05)
    return np.array(out)


def upload(url: str, path: Path) -> str:
    with path.open("rb") as fh:
        r = httpx.post(url + "/v1/datasets", files=[("files", (path.name, fh))], timeout=300)
    r.raise_for_status()
    return r.json()["id"]


def healthz_under_jobs(url: str, tmp: Path, rng: np.random.Generator) -> None:
    from geodesy.io import write_station_csv
    from geodesy.stations import StationSet

    src, tgt, cov = network(20_000, rng)
    ids = tuple(f"S{i}" for i in range(len(src)))
    paths = []
    for name, xyz in (("big1.csv", src), ("big2.csv", tgt)):
        write_station_csv(StationSet(ids, xyz, cov, np.full(len(ids), np.nan)), tmp / name)
        paths.append(tmp / name)
    big = [upload(url, p) for p in paths]
    small_src, small_tgt, small_cov = network(10, rng)
    small_ids = tuple(f"S{i}" for i in range(10))
    for name, xyz in (("small1.csv", small_src), ("small2.csv", small_tgt)):
        write_station_csv(StationSet(small_ids, xyz, small_cov, np.full(10, np.nan)), tmp / name)
    small = [upload(url, tmp / n) for n in ("small1.csv", "small2.csv")]
    idle = healthz_latency(url, 3.0)
    t0 = time.perf_counter()
    analysis = httpx.post(
        url + "/v1/analyses",
        json={"source": {"dataset": big[0]}, "target": {"dataset": big[1]}, "detection": "none"},
        timeout=60,
    ).json()
    batch = httpx.post(
        url + "/v1/batches",
        json={"reference": {"dataset": small[0]}, "epochs": [{"dataset": small[1]}] * 2000},
        timeout=60,
    ).json()
    probes, done = [], {}
    while len(done) < 2:
        probes.append(healthz_latency(url, 1.0))
        for job in (analysis, batch):
            state = httpx.get(f"{url}/v1/jobs/{job['id']}", timeout=30).json()
            if state["state"] in ("succeeded", "failed") and job["id"] not in done:
                done[job["id"]] = (state["state"], time.perf_counter() - t0)
    busy = np.concatenate(probes)
    print()
    print(f"{'GET /healthz':<40} {'probes':>6} {'p50 [ms]':>9} {'p99 [ms]':>9} {'max [ms]':>9}")
    for label, lat in (("idle", idle), ("20,000-station job + 2,000-epoch batch", busy)):
        p50, p99 = np.percentile(lat, [50, 99]) * 1e3
        print(f"{label:<40} {len(lat):>6} {p50:>9.1f} {p99:>9.1f} {1e3 * lat.max():>9.1f}")
    for name, job in (("20,000-station analysis", analysis), ("2,000-epoch batch", batch)):
        state, seconds = done[job["id"]]
        print(f"{name}: {state} after {seconds:.1f} s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--requests", type=int, default=200)
    parser.add_argument("--workers", type=int, default=1, help="server processes")
    opts = parser.parse_args()
    rng = np.random.default_rng(5)
    with tempfile.TemporaryDirectory() as tmp:
        proc, url = start_server(Path(tmp) / "var", opts.workers)
        try:
            print(f"python -m app, {opts.workers} worker process(es), SQLite")
            similarity_load(url, opts.requests, rng)
            healthz_under_jobs(url, Path(tmp), rng)
        finally:
            proc.terminate()
            proc.wait(timeout=30)


if __name__ == "__main__":
    main()
