"""Sweeps from Python: ``svquad.sweep(spec)`` flies a sweep file's runs on every core of this
machine, or as tasks on a Ray cluster, and gives the same table either way.

Every run is flown in Rust (``svquad._core.SweepPlan``); Ray only carries the sweep's texts to
its workers and their results back, so a worker needs svquad installed but no file.
"""

from __future__ import annotations

import csv
import io
import os
from typing import TYPE_CHECKING, Any, Optional, Union

import numpy as np
import numpy.typing as npt

from ._core import SweepPlan, sweep_texts

if TYPE_CHECKING:
    from ray import ObjectRef

# The texts a sweep is made of (as sweep_texts gives them) and one run's result (as
# SweepPlan.run_chunk gives it): what crosses to a Ray worker and back.
Texts = tuple[str, str, str, str]
Result = tuple[int, list[float], float, str]
# A column of the summary table: numbers as an array, anything else as text.
Column = Union[npt.NDArray[np.float64], npt.NDArray[np.int64], list[str]]
StrPath = Union[str, "os.PathLike[str]"]


def sweep(
    spec: StrPath,
    out: Optional[StrPath] = None,
    jobs: Optional[int] = None,
    ray: Optional[str] = None,
    chunks: Optional[int] = None,
) -> dict[str, Column]:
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


def _on_ray(texts: Texts, n: int, address: str, chunks: Optional[int]) -> list[Result]:
    import ray

    if not ray.is_initialized():
        ray.init(address=address, log_to_driver=False)
    if chunks is None:
        chunks = max(1, 4 * int(ray.cluster_resources().get("CPU", 1)))
    chunks = max(1, min(int(chunks), n))
    bounds = [(n * k // chunks, n * (k + 1) // chunks) for k in range(chunks)]
    pending = [_fly_chunk.remote(texts, a, b) for a, b in bounds if b > a]
    results: list[Result] = []
    for part in ray.get(pending):
        results.extend(part)
    return results


def _fly_chunk_impl(texts: Texts, start: int, stop: int) -> list[Result]:
    # One core per task: Ray runs as many tasks on a node as it has CPUs.
    return SweepPlan(*texts).run_chunk(start, stop, 1)


class _RemoteChunk:
    """``ray.remote`` applied on first use, so that importing svquad needs no Ray."""

    _remote: Any = None

    def remote(self, texts: Texts, start: int, stop: int) -> ObjectRef[list[Result]]:
        if self._remote is None:
            import ray

            type(self)._remote = ray.remote(num_cpus=1)(_fly_chunk_impl)
        ref: ObjectRef[list[Result]] = self._remote.remote(texts, start, stop)
        return ref


_fly_chunk = _RemoteChunk()


def _columns(table_csv: str) -> dict[str, Column]:
    rows = list(csv.reader(io.StringIO(table_csv)))
    header, body = rows[0], rows[1:]
    out: dict[str, Column] = {}
    for j, name in enumerate(header):
        values = [r[j] for r in body]
        try:
            numbers = np.array([float(v) for v in values])
        except ValueError:
            out[name] = values
            continue
        out[name] = numbers.astype(np.int64) if name == "run" else numbers
    return out
