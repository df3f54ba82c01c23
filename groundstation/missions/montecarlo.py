"""Many seeded trials on any :class:`concurrent.futures.Executor`, in order, with progress.

:func:`run_batch` submits one :func:`~.trial.run_trial` per spec to the executor it is given
(a process pool, a Dask cluster's executor, or none: in this process) and returns the results
in trial order, whatever order they finish in; every trial's seed is its own child of the
batch seed (:func:`~.trial.trial_specs`), so the results do not depend on the executor or the
number of workers.  :func:`open_executor` makes the executor ``--workers`` and
``--scheduler`` ask for; a Dask scheduler address needs the ``cluster`` extra
(``pip install 'quadstack[cluster]'``).
"""

from __future__ import annotations

import contextlib
import multiprocessing
import sys
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed

from protocol.blas_threads import one_blas_thread
from protocol.errors import ConfigError

from .trial import TrialSpec, run_trial

#: Seconds to wait for a Dask scheduler before giving up with one line.
SCHEDULER_TIMEOUT_S = 5.0

Progress = Callable[[int, int], None]


class ProgressBar:
    """``[#####.....] 37/100 trials 4.2 s`` on a stream (stderr), redrawn in place."""

    def __init__(self, total: int, stream=None, width: int = 30, label: str = "trials"):
        self.total = total
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.label = label
        self._t0 = time.perf_counter()

    def __call__(self, done: int, total: int) -> None:
        filled = round(self.width * done / max(total, 1))
        self.stream.write(f"\r[{'#' * filled}{'.' * (self.width - filled)}] {done}/{total} "
                          f"{self.label} {time.perf_counter() - self._t0:.1f} s")
        if done >= total:
            self.stream.write("\n")
        self.stream.flush()


class InProcessExecutor(Executor):
    """Runs each submission at once in this process (``--workers 1``: no pool to start)."""

    def submit(self, fn, /, *args, **kwargs) -> Future:
        future: Future = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # the caller's result() re-raises it
            future.set_exception(exc)
        return future


def run_batch(specs: list[TrialSpec], executor: Executor | None = None, *,
              progress: Progress | None = None) -> list[dict]:
    """Run every spec (on ``executor``, or in this process); results in trial order."""
    total = len(specs)
    if progress is not None:
        progress(0, total)
    if executor is None or isinstance(executor, InProcessExecutor):
        out = []
        for spec in specs:
            try:
                out.append(run_trial(spec))
            except Exception as exc:
                out.append(failed_trial(spec, exc))
            if progress is not None:
                progress(len(out), total)
        return out
    futures = {executor.submit(run_trial, spec): spec for spec in specs}
    results: dict[int, dict] = {}
    for future in as_completed(futures):
        spec = futures[future]
        try:
            results[spec.index] = future.result()
        except Exception as exc:
            results[spec.index] = failed_trial(spec, exc)
        if progress is not None:
            progress(len(results), total)
    return [results[spec.index] for spec in specs]


def failed_trial(spec: TrialSpec, exc: Exception) -> dict:
    """What a trial that raised reports (the batch goes on; the error is in its outcome)."""
    text = str(exc).strip().splitlines()
    return {"index": spec.index, "finished": False, "crash": None,
            "outcome": f"error: {exc.__class__.__name__}" + (f": {text[0]}" if text else "")}


def process_pool(workers: int) -> ProcessPoolExecutor:
    """A pool of ``workers`` processes; forked where the platform can (the workers inherit
    the imported modules and what this process has planned and designed already), each with
    one BLAS thread (:func:`protocol.blas_threads.one_blas_thread`)."""
    methods = multiprocessing.get_all_start_methods()
    context = multiprocessing.get_context("fork" if "fork" in methods else None)
    return ProcessPoolExecutor(max_workers=workers, mp_context=context,
                               initializer=one_blas_thread)


@contextlib.contextmanager
def open_executor(workers: int = 1, scheduler: str | None = None) -> Iterator[Executor]:
    """The executor for ``--workers`` / ``--scheduler`` (closed on exit).

    Raises
    ------
    ConfigError
        A scheduler address without the ``cluster`` extra, or one that does not answer.
    """
    if scheduler is not None:
        with _dask_executor(scheduler) as executor:
            yield executor
        return
    if workers <= 1:
        yield InProcessExecutor()
        return
    pool = process_pool(workers)
    try:
        yield pool
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


@contextlib.contextmanager
def _dask_executor(address: str) -> Iterator[Executor]:
    try:
        from distributed import Client
    except ImportError:
        raise ConfigError("a Dask scheduler needs the cluster extra "
                          "(pip install 'quadstack[cluster]')", key="--scheduler") from None
    if not address.startswith(("tcp://", "tls://", "inproc://", "ucx://")):
        raise ConfigError(f"not a scheduler address: {address!r} (tcp://HOST:PORT)",
                          key="--scheduler")
    try:
        client = Client(address, timeout=SCHEDULER_TIMEOUT_S, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise ConfigError(f"no Dask scheduler answers at {address} within "
                          f"{SCHEDULER_TIMEOUT_S:g} s ({exc.__class__.__name__})",
                          key="--scheduler") from None
    try:
        client.run(one_blas_thread)        # the workers imported numpy long before this
        yield client.get_executor(pure=False)
    finally:
        client.close()
