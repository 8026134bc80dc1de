"""Batch reprocessing on a real dask.distributed cluster (processes on loopback, 2 workers):
the CLI's CSV and the service's batch job equal the in-process run byte for byte."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from geodesy.cli import main
from geodesy.io import read_stations, write_station_csv
from geodesy.stations import StationSet

distributed = pytest.importorskip("distributed")  # the dask extra, installed by make test

DATA = Path(__file__).resolve().parents[1] / "data"
REFERENCE = DATA / "istanbul_1997-10.csv"


@pytest.fixture(scope="module")
def cluster():
    """A LocalCluster of 2 worker processes on 127.0.0.1 (no dashboard)."""
    from tests.dask_cluster import loopback_cluster

    with loopback_cluster(2) as c:
        yield c


def _tasks_run(cluster) -> int:
    """How many chunks of epochs the cluster's workers have run (its scheduler's count)."""
    prefix = cluster.scheduler.task_prefixes.get("estimate_chunk")
    return 0 if prefix is None else prefix.state_counts["memory"]


def _epoch_files(folder: Path, count: int) -> list[str]:
    """``count`` epochs of the Istanbul stations: a creeping shift plus noise (seeded)."""
    ref = read_stations(REFERENCE)
    rng = np.random.default_rng(11)
    L = np.linalg.cholesky(ref.cov)
    paths = []
    for k in range(count):
        xyz = ref.xyz + 1e-4 * k * np.array([1.0, -2.0, 0.5])
        xyz = xyz + np.einsum("nij,nj->ni", L, rng.standard_normal(xyz.shape))
        path = folder / f"epoch{k:03d}.csv"
        epochs = np.full(len(ref.ids), 1998.0 + k / 365.25)
        write_station_csv(StationSet(ref.ids, xyz, ref.cov, epochs), path)
        paths.append(str(path))
    return paths


def test_geodesy_batch_on_a_cluster_equals_the_in_process_run(
    tmp_path: Path, cluster, capsys
) -> None:
    files = _epoch_files(tmp_path, 200)
    broken = tmp_path / "broken.csv"
    broken.write_text("station,x_m\nA,1\n")
    files.insert(57, str(broken))
    local, remote = tmp_path / "local.csv", tmp_path / "remote.csv"
    assert main(["batch", str(REFERENCE), *files, "-o", str(local)]) == 0
    address = cluster.scheduler_address
    before = _tasks_run(cluster)
    assert main(["batch", str(REFERENCE), *files, "-o", str(remote), "--scheduler", address]) == 0
    assert _tasks_run(cluster) - before == 5  # 201 epochs in chunks of 50, on the workers
    err = capsys.readouterr().err
    assert "broken.csv" in err and "batch 201/201" in err  # progress from the futures
    assert remote.read_bytes() == local.read_bytes()
    lines = local.read_text().splitlines()
    assert len(lines) == 202 and lines[58].startswith(str(broken)) and "missing" in lines[58]


def test_the_service_batch_job_on_a_cluster(tmp_path: Path, cluster) -> None:
    from tests.app.conftest import make_client

    files = _epoch_files(tmp_path, 40)
    bodies = {}
    before = _tasks_run(cluster)
    for scheduler in (None, cluster.scheduler_address):
        with make_client(
            tmp_path / str(bool(scheduler)), load_samples=False, dask_scheduler=scheduler
        ) as client:
            ids = []
            # the AUSPOS sites share no station with the reference: an error row
            for path in [str(REFERENCE), *files, str(DATA / "sinex" / "auspos_str1_excerpt.snx")]:
                with open(path, "rb") as fh:
                    r = client.post("/v1/datasets", files=[("files", (Path(path).name, fh))])
                assert r.status_code == 201, r.text
                ids.append(r.json()["id"])
            body = {
                "reference": {"dataset": ids[0]},
                "epochs": [{"dataset": i} for i in ids[1:]],
            }
            job = client.post("/v1/batches", json=body).json()
            assert "id" in job, job
            for _ in range(600):
                state = client.get(f"/v1/jobs/{job['id']}").json()
                if state["state"] in ("succeeded", "failed"):
                    break
                time.sleep(0.05)
            assert state["state"] == "succeeded", state
            bodies[scheduler] = client.get(state["result_url"] + "/results.csv").text
    assert _tasks_run(cluster) - before == 1  # 41 epochs: one chunk, run by a worker
    # the dataset ids differ between the two services; every other cell is equal, as text
    local, remote = ([line.split(",", 1)[1] for line in b.splitlines()] for b in bodies.values())
    assert remote == local and len(local) == 42
    assert "only 0 stations in common" in local[-1]


def test_monitor_backfill_on_a_cluster_equals_the_in_process_run(
    tmp_path: Path, cluster, capsys
) -> None:
    """``geodesy monitor ingest --scheduler``: the analyses of the 60-day slope run as chunks
    on the workers; the stored states, series and alerts equal the in-process run."""
    import json

    from tests.app.slope import DAYS, slope_epochs, write_station_files

    files = [str(p) for p in write_station_files(slope_epochs(), tmp_path / "epochs")]
    bad = tmp_path / "epochs" / "bad.csv"
    bad.write_text("station,x_m,y_m,z_m\nA,1,2\n")
    files.insert(30, str(bad))
    prefix = "analyze_chunk"
    counts = cluster.scheduler.task_prefixes
    before = 0 if prefix not in counts else counts[prefix].state_counts["memory"]
    documents = {}
    for name, extra in (("local", []), ("remote", ["--scheduler", cluster.scheduler_address])):
        store = ["--data-dir", str(tmp_path / name)]
        assert main(["monitor", "init", "slope", "--alpha", "1e-4", *store]) == 0
        assert main(["monitor", "ingest", "slope", *files, *store, *extra]) == 3
        err = capsys.readouterr().err
        assert f"{DAYS} epochs ingested, 0 already there, 1 failed" in err, err
        assert "bad.csv, line 1: missing column" in err
        assert f"ingest {2 * len(files)}/{2 * len(files)}" in err  # analysed and written
        assert main(["monitor", "status", "slope", "--json", *store]) == 0
        status = json.loads(capsys.readouterr().out)
        report = tmp_path / f"{name}.html"
        assert main(["monitor", "report", "slope", "-o", str(report), *store]) == 0
        capsys.readouterr()
        documents[name] = (status["stations"], status.get("alerts"), report.stat().st_size)
    # the reference goes first, the bad file fails on storing: 59 analyses in 2 chunks
    assert counts[prefix].state_counts["memory"] - before == 2
    assert documents["remote"] == documents["local"]
    assert {s["state"] for s in documents["local"][0]} == {"ok", "alarm"}


def test_series_velocity_on_a_cluster_equals_the_in_process_run(
    tmp_path: Path, cluster, capsys
) -> None:
    """``geodesy series velocity --scheduler``: 12 series (the real ones, copied, and a
    broken file) fitted one a task on the workers, with a step list; the CSV equals the
    in-process one byte for byte."""
    series = DATA / "timeseries"
    files = []
    for k in range(11):
        name = ("MXTM.NA.tenv3", "P156.pbo.final_igs08.pos")[k % 2]
        copy = tmp_path / f"{k:02d}_{name}"
        copy.write_bytes((series / name).read_bytes())
        files.append(str(copy))
    broken = tmp_path / "broken.tenv3"
    broken.write_text("nonsense\n")
    files.insert(4, str(broken))
    steps = tmp_path / "steps.txt"
    steps.write_text("MXTM  17SEP19  2  501.1872  120.50  7.1  us2000ar20\n")
    args = ["series", "velocity", *files, "--noise", "flicker+white", "--steps", str(steps)]
    local, remote = tmp_path / "local.csv", tmp_path / "remote.csv"
    assert main([*args, "-o", str(local)]) == 3
    counts = cluster.scheduler.task_prefixes
    before = counts["velocity_chunk"].state_counts["memory"] if "velocity_chunk" in counts else 0
    assert main([*args, "-o", str(remote), "--scheduler", cluster.scheduler_address]) == 3
    assert counts["velocity_chunk"].state_counts["memory"] - before == 12
    err = capsys.readouterr().err
    assert "broken.tenv3" in err and "series velocity 12/12" in err
    assert remote.read_bytes() == local.read_bytes()
    assert len(local.read_text().splitlines()) == 1 + 2 * 11
