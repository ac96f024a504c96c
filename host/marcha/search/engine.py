"""Where the search's evaluations run: in this process, a local process pool (the default), or a
Dask distributed cluster (``--cluster ADDRESS``, or ``local`` for a LocalCluster on this machine).

Dask rather than Ray: ``distributed`` is pure Python on PyPI (a few MB, no daemon or object store to
run), its LocalCluster is the same scheduler and workers as a real cluster (so CI tests the real
path), and ``Client("tcp://host:8786")`` joins an existing cluster (``dask scheduler`` /
``dask worker`` on the machines). Every engine runs the same pure function
(marcha.search.evaluate.evaluate) on the same tasks and the search orders the results by candidate
index, so the figures do not depend on the engine, the worker count or the completion order.
"""
from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Iterable, Iterator

from marcha.search.evaluate import evaluate


class EngineError(RuntimeError):
    pass


class InProcess:
    name = "in-process"
    workers = 1

    def map(self, tasks: Iterable[dict]) -> Iterator[dict]:
        for t in tasks:
            yield evaluate(t)

    def close(self) -> None:
        pass


def _ignore_sigint() -> None:
    """Pool workers leave Ctrl-C to the search (which checkpoints and stops); a worker killed by it
    would break the pool instead."""
    import signal
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class Pool:
    """A local process pool of ``jobs`` workers, kept over the whole search."""
    name = "process pool"

    def __init__(self, jobs: int):
        self.workers = jobs
        self._ex = ProcessPoolExecutor(max_workers=jobs, initializer=_ignore_sigint)

    def map(self, tasks):
        futs = [self._ex.submit(evaluate, t) for t in tasks]
        try:
            for f in as_completed(futs):
                yield f.result()
        finally:
            for f in futs:
                f.cancel()

    def close(self) -> None:
        self._ex.shutdown(wait=True, cancel_futures=True)


class DaskEngine:
    """A Dask distributed client: ``address`` "local" starts a LocalCluster of ``jobs`` single-thread
    worker processes (processes=False: threads of this process, for tests); otherwise the address of
    a running scheduler (tcp://host:8786)."""
    name = "dask"

    def __init__(self, address: str, jobs: int = 2, processes: bool = True):
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise EngineError("--cluster needs Dask distributed: pip install 'marcha[search]' "
                              "(make setup installs it)") from None
        self._cluster = None
        try:
            if address == "local":
                self._cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=processes,
                                             dashboard_address=None, silence_logs=40)
                self.client = Client(self._cluster)
            else:
                self.client = Client(address, timeout=30)
        except (OSError, TimeoutError, ValueError) as e:
            if self._cluster is not None:
                self._cluster.close()
            raise EngineError(f"--cluster {address}: cannot connect: {e}") from None
        self.address = address
        self.workers = len(self.client.scheduler_info()["workers"]) or jobs

    def map(self, tasks):
        from distributed import as_completed as das_completed
        futs = [self.client.submit(evaluate, t, pure=False) for t in tasks]
        try:
            for f in das_completed(futs):
                yield f.result()
        finally:
            self.client.cancel([f for f in futs if not f.done()])

    def close(self) -> None:
        self.client.close()
        if self._cluster is not None:
            self._cluster.close()


def make_engine(jobs: int, cluster: str | None = None, processes: bool = True):
    if cluster:
        return DaskEngine(cluster, jobs, processes)
    return InProcess() if jobs <= 1 else Pool(jobs)
