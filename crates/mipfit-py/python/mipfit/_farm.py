"""mipfit.batch(..., client=...): the same jobs as mipfit batch, one Dask task each.

Each task calls the extension in a worker (``_mipfit._batch_one``): it hashes the job's inputs,
fits only on a cache miss, stores the entry by an atomic rename and links the outputs, so a
task that is retried (its worker died) or that races another finds the cache and leaves every
output complete and written once. The cache must be a folder every worker sees (a local path
for a LocalCluster, a shared file system on a farm).
"""

import contextlib
import os
import time

from . import _mipfit


@contextlib.contextmanager
def local_client():
    """The embedded default farm: a LocalCluster of worker processes (one per core, one
    thread each) on 127.0.0.1."""
    from distributed import Client, LocalCluster

    with LocalCluster(processes=True, threads_per_worker=1, host="127.0.0.1",
                      dashboard_address=None) as cluster, Client(cluster) as client:
        yield client


def _run_one(source, index, out, cache, options, max_memory):
    # Imported in the worker: the task ships only plain arguments.
    from mipfit import _mipfit as ext

    return ext._batch_one(source, index, out, cache=cache, options=options,
                          max_memory=max_memory)


def batch_on(client, source, out, *, cache=None, options=None, max_memory=None,
             progress=None, retries=3):
    """Runs every job of `source` as one task on `client` (a distributed.Client) and writes
    out/batch-report.json, as mipfit.batch does; returns the report."""
    from distributed import as_completed

    source, out = os.fspath(source), os.fspath(out)
    # None: each worker takes the default, out/.mipfit-cache, the same folder for all.
    cache = os.fspath(cache) if cache is not None else None
    os.makedirs(out, exist_ok=True)
    n = _mipfit._batch_count(source, options)
    t = time.monotonic()
    futures = [
        client.submit(_run_one, source, i, out, cache, options, max_memory,
                      key=f"mipfit-batch-{i}-{time.time_ns()}", pure=False, retries=retries)
        for i in range(n)
    ]
    index = {f.key: i for i, f in enumerate(futures)}
    results = [None] * n
    done = 0
    for f in as_completed(futures):
        i = index[f.key]
        try:
            results[i] = f.result()
        except Exception as e:  # the task itself failed (not the job): report it as the job's
            results[i] = {"name": "", "input": "", "key": None, "cache_hit": False,
                          "seconds": 0.0, "fit_seconds": None, "outputs": [],
                          "figures": None, "error": f"task failed: {e}"}
        done += 1
        if progress is not None:
            progress(done, n)
    return _mipfit._batch_report(out, results, time.monotonic() - t)
