"""Sweeps from Python: ``svquad.sweep(spec)`` flies a sweep file's runs on every core of this
machine, or as tasks on a Ray cluster, and gives the same table either way.

Every run is flown in Rust (``svquad._core.SweepPlan``); Ray only carries the sweep's texts to
its workers and their results back, so a worker needs svquad installed but no file.
"""

import csv
import io

import numpy as np

from ._core import SweepPlan, sweep_texts


def sweep(spec, out=None, jobs=None, ray=None, chunks=None):
    """Fly the sweep file ``spec`` and return its summary table as a dict of columns (run
    order; numbers as float arrays, text as lists): ``pandas.DataFrame(svquad.sweep(...))``.

    - ``out``: a folder to write ``summary.csv`` and the plots into, as ``svquad sweep --out``.
    - ``jobs``: threads on this machine (default: one per core).
    - ``ray``: ``None`` flies here; ``"auto"`` joins the running Ray cluster (``ray start``),
      any other string is a cluster address (``"127.0.0.1:6379"``, ``"ray://…"``); if
      ``ray.init`` was already called, that cluster is used. Each Ray task flies a chunk of
      runs on one core (``chunks`` of them, default four per CPU of the cluster).

    The table is the same whatever ``jobs``, ``ray`` and ``chunks`` are.
    """
    texts = sweep_texts(str(spec))
    plan = SweepPlan(*texts)
    n = len(plan)
    if ray is None:
        results = plan.run_chunk(0, n, jobs)
    else:
        results = _on_ray(texts, n, ray, chunks)
    if out is not None:
        plan.write(results, str(out))
    return _columns(plan.table_csv(results))


def _on_ray(texts, n, address, chunks):
    import ray

    if not ray.is_initialized():
        ray.init(address=address, log_to_driver=False)
    if chunks is None:
        chunks = max(1, 4 * int(ray.cluster_resources().get("CPU", 1)))
    chunks = max(1, min(int(chunks), n))
    bounds = [(n * k // chunks, n * (k + 1) // chunks) for k in range(chunks)]
    pending = [_fly_chunk.remote(texts, a, b) for a, b in bounds if b > a]
    results = []
    for part in ray.get(pending):
        results.extend(part)
    return results


def _fly_chunk_impl(texts, start, stop):
    # One core per task: Ray runs as many tasks on a node as it has CPUs.
    return SweepPlan(*texts).run_chunk(start, stop, 1)


class _RemoteChunk:
    """``ray.remote`` applied on first use, so that importing svquad needs no Ray."""

    _remote = None

    def remote(self, *args):
        if self._remote is None:
            import ray

            type(self)._remote = ray.remote(num_cpus=1)(_fly_chunk_impl)
        return self._remote.remote(*args)


_fly_chunk = _RemoteChunk()


def _columns(table_csv):
    rows = list(csv.reader(io.StringIO(table_csv)))
    header, body = rows[0], rows[1:]
    out = {}
    for j, name in enumerate(header):
        values = [r[j] for r in body]
        try:
            out[name] = np.array([float(v) for v in values])
            if name == "run":
                out[name] = out[name].astype(np.int64)
        except ValueError:
            out[name] = values
    return out
