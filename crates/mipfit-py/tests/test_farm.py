"""mipfit.batch(..., client=...) on a Dask LocalCluster: the farm's outputs equal a serial
run's byte for byte, survive a worker killed mid-run, and a second run is all cache hits."""

import json
import os
import signal
import subprocess
import sys

import pytest

import mipfit
from test_mipfit import NORMAL

distributed = pytest.importorskip("distributed")

ROUGHNESS = [0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.55]


def manifest(tmp_path):
    m = tmp_path / "jobs.json"
    m.write_text(json.dumps({
        "defaults": {"brdf": "ggx", "normal": str(NORMAL)},
        "jobs": [{"name": f"r{i}", "roughness": r} for i, r in enumerate(ROUGHNESS)],
    }))
    return m


def files(d):
    return sorted(p for p in os.listdir(d) if p != ".mipfit-cache")


def test_a_farm_equals_a_serial_run_survives_a_killed_worker_and_reruns_from_the_cache(tmp_path):
    m = manifest(tmp_path)
    serial = mipfit.batch(m, tmp_path / "serial")
    assert serial["summary"]["succeeded"] == len(ROUGHNESS)
    farm = tmp_path / "farm"
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        # The network stays on loopback.
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        workers = client.scheduler_info()["workers"]
        assert len(workers) == 2
        assert all(a.startswith("tcp://127.0.0.1:") for a in workers)
        pids = client.run(os.getpid)
        killed = []

        def progress(done, total):
            # Once the first job is back, kill a worker while the others are in flight.
            if not killed:
                pid = sorted(pids.values())[0]
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)

        report = mipfit.batch(m, farm, client=client, progress=progress)
        assert killed
        assert report["summary"]["succeeded"] == len(ROUGHNESS), report
        # Every output exactly once, complete, no temporary name left.
        want = files(tmp_path / "serial")
        assert all(f"r{i}.ktx2" in want for i in range(len(ROUGHNESS)))
        assert files(farm) == want
        for name in want:
            if name.endswith(".ktx2"):
                assert (farm / name).read_bytes() == (tmp_path / "serial" / name).read_bytes(), name
        for i in range(len(ROUGHNESS)):
            mipfit.read_chain(farm / f"r{i}.ktx2")
        entries = [e for e in os.listdir(farm / ".mipfit-cache") if not e.startswith("tmp-")]
        assert len(entries) == len(ROUGHNESS)
        # A second run: every job from the cache.
        again = mipfit.batch(m, farm, client=client)
        assert again["summary"]["cache_hits"] == len(ROUGHNESS)
        assert files(farm) == want
        assert not any(e.startswith("tmp-") for e in os.listdir(farm / ".mipfit-cache"))
        # The CLI on the same scheduler (its driver runs this interpreter).
        exe = os.environ.get("MIPFIT_BIN")
        if exe:
            cli_out = tmp_path / "cli-farm"
            r = subprocess.run(
                [exe, "--quiet", "batch", str(m), "-o", str(cli_out), "--scheduler",
                 cluster.scheduler_address],
                capture_output=True, text=True, env={**os.environ, "MIPFIT_PYTHON": sys.executable})
            assert r.returncode == 0, r.stderr
            assert f"{len(ROUGHNESS)} jobs: {len(ROUGHNESS)} succeeded (0 from the cache)" in r.stdout
            assert files(cli_out) == want
            for name in want:
                if name.endswith(".ktx2"):
                    assert (cli_out / name).read_bytes() == (farm / name).read_bytes(), name


def test_the_embedded_local_cluster_gives_the_serial_bytes(tmp_path):
    m = manifest(tmp_path)
    mipfit.batch(m, tmp_path / "serial")
    report = mipfit.batch(m, tmp_path / "local", client="local")
    assert report["summary"]["succeeded"] == len(ROUGHNESS)
    for name in files(tmp_path / "serial"):
        if name.endswith(".ktx2"):
            assert (tmp_path / "local" / name).read_bytes() == \
                (tmp_path / "serial" / name).read_bytes(), name
