"""Fan embarrassingly parallel per-task work out: serially, to local processes, or to a Ray cluster.

One function, :func:`fan_out`: a per-task function and a list of task specs in, the results out in the
order of the specs, whatever the backend and whatever order the tasks finish in. It is not a scheduler:

- ``serial`` (the default, no dependency): a loop in this process;
- ``process``: a :class:`concurrent.futures.ProcessPoolExecutor` with the ``forkserver`` start method
  (``spawn`` where that is missing), ``workers`` processes, at most ``workers`` tasks in flight;
- ``ray`` (extra ``ray``): one Ray task per spec (1 CPU each) on the cluster at ``ray_address``, or on a
  local instance with ``workers`` CPUs when the address is ``"local"``; an instance this process already
  started (``ray.init``) is used as it is.

With ``results_dir`` every result is written to ``results_dir/<index>.pkl`` (with its spec) as soon as it
comes back, so that an interrupted or failed run restarted with ``resume=True`` only runs the tasks
missing there. A task whose worker process died (killed, out of memory, node lost) is run again, up to
``retries`` more times, then :class:`WorkerLostError` names it: a task is never silently dropped. An
exception raised by the task function itself is not retried (it is deterministic): :class:`TaskError`
names the task and chains the original error. A tqdm bar counts the finished tasks.

The function and the specs must be picklable (a module-level function, ``functools.partial`` of one,
plain data) and the project must be importable on every worker (installed, or on ``PYTHONPATH``).
"""

from __future__ import annotations

import os
import pickle
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from pkm_env.errors import InvalidInputError
from pkm_env.fileio import atomic_write

__all__ = ["fan_out", "backend_name", "TaskError", "WorkerLostError", "add_fan_out_arguments", "fan_out_options",
           "LOCAL_RAY"]

#: the ``ray_address`` that starts a local Ray instance (``--ray`` without an address)
LOCAL_RAY = "local"


class TaskError(RuntimeError):
    """The per-task function raised on one task (``index``, ``spec``); the original error is chained."""

    def __init__(self, index: int, spec, message: str):
        super().__init__(f"task {index} ({spec!r}) failed: {message}")
        self.index, self.spec = index, spec


class WorkerLostError(RuntimeError):
    """The worker running task ``index`` died more than ``retries`` times."""

    def __init__(self, index: int, spec, attempts: int, message: str = ""):
        super().__init__(f"task {index} ({spec!r}): its worker died {attempts} times{': ' + message if message else ''}"
                         "; not retried further")
        self.index, self.spec, self.attempts = index, spec, attempts


def backend_name(workers: int = 1, ray_address: str | None = None) -> str:
    """``"ray"`` with an address, ``"process"`` with ``workers > 1``, else ``"serial"``."""
    if ray_address is not None:
        return "ray"
    return "process" if workers > 1 else "serial"


def add_fan_out_arguments(parser, workers: int | None = 1, workers_help: str = "1: serial, in this process") -> None:
    """``--workers N``, ``--ray [ADDRESS]`` and ``--resume`` of the commands that fan tasks out.

    ``workers``: the default of ``--workers`` (``workers_help`` says what it means).
    """
    parser.add_argument("--workers", type=int, default=workers, metavar="N",
                        help=f"local worker processes (default {workers_help}); with --ray: the CPUs of the "
                             "local Ray instance")
    parser.add_argument("--ray", nargs="?", const=LOCAL_RAY, default=None, metavar="ADDRESS",
                        help="run the tasks on Ray: the cluster at ADDRESS (e.g. 10.0.0.1:6379, or 'auto'), or a "
                             "local instance when no address is given (extra ray)")
    parser.add_argument("--resume", action="store_true",
                        help="keep the per-task results an interrupted or failed run left and run only the rest")


def fan_out_options(args) -> dict:
    """The :func:`fan_out` keyword arguments ``workers``, ``ray_address``, ``resume`` of parsed arguments."""
    workers = getattr(args, "workers", 1)
    if not (isinstance(workers, int) and workers >= 1):
        raise InvalidInputError(f"--workers must be an integer >= 1, got {workers!r}")
    return {"workers": workers, "ray_address": getattr(args, "ray", None), "resume": bool(getattr(args, "resume",
                                                                                                   False))}


def _result_path(results_dir: Path, index: int) -> Path:
    return results_dir / f"{index:06d}.pkl"


def _load_done(results_dir: Path, specs: Sequence, resume: bool) -> dict:
    """The results already on disk (``resume``), checked against the specs; without ``resume``, none."""
    results_dir.mkdir(parents=True, exist_ok=True)
    done = {}
    for f in sorted(results_dir.glob("*.pkl")):
        if not resume:
            f.unlink()
            continue
        try:
            index = int(f.stem)
            with open(f, "rb") as fh:
                saved = pickle.load(fh)
        except (ValueError, OSError, EOFError, pickle.UnpicklingError):
            f.unlink()                       # a file cut short by the interruption: run that task again
            continue
        if index >= len(specs) or saved["spec"] != specs[index]:
            raise InvalidInputError(f"resume: {str(f)!r} holds the result of another task ({saved['spec']!r}, "
                                    f"expected {specs[index] if index < len(specs) else None!r}); run with the "
                                    "same arguments as the interrupted run, or without --resume")
        done[index] = saved["result"]
    return done


def _save(results_dir: Path | None, index: int, spec, result) -> None:
    if results_dir is None:
        return
    record = {"spec": spec, "result": result}    # a result file is whole or absent
    atomic_write(_result_path(results_dir, index), lambda fh: pickle.dump(record, fh, protocol=pickle.HIGHEST_PROTOCOL),
                 binary=True, fsync=False)


def fan_out(fn: Callable, specs: Sequence, *, workers: int = 1, ray_address: str | None = None,
            results_dir=None, resume: bool = False, retries: int = 2, progress: bool = True,
            desc: str = "tasks", cost: Callable | None = None) -> list:
    """``[fn(spec) for spec in specs]``, the calls spread over ``workers`` processes or a Ray cluster.

    Parameters
    ----------
    fn : callable
        ``fn(spec) -> result``, picklable (module level) for the process and Ray backends.
    specs : sequence
        One picklable spec per task; compared with ``==`` against the saved ones on resume.
    workers : int
        Local processes (>= 1; 1 and no ``ray_address``: serial, in this process); for a local Ray
        instance, its number of CPUs.
    ray_address : str, optional
        Run on Ray: a cluster address (``"auto"``, ``"HOST:6379"``, ``"ray://HOST:10001"``) or
        :data:`LOCAL_RAY` for a local instance.
    results_dir : path, optional
        Folder of the per-task result files (created); without ``resume`` the files there are removed.
    resume : bool
        Keep the results in ``results_dir`` and run only the missing tasks.
    retries : int
        Further attempts of a task whose worker died (>= 0).
    progress : bool
        A tqdm bar on stderr counting finished tasks.
    desc : str
        The bar's label.
    cost : callable, optional
        ``cost(spec) -> float``, an estimate of a task's run time: the tasks are started longest first
        (so that the last ones to finish are short and the workers idle less at the end). It changes
        only the order in which tasks start, never the results or their order.

    Returns
    -------
    list
        The results, in the order of ``specs``.

    """
    if not (isinstance(workers, int) and workers >= 1):
        raise InvalidInputError(f"workers must be an integer >= 1, got {workers!r}")
    if not (isinstance(retries, int) and retries >= 0):
        raise InvalidInputError(f"retries must be an integer >= 0, got {retries!r}")
    if resume and results_dir is None:
        raise InvalidInputError("resume needs a results_dir (the folder of the per-task results)")
    specs = list(specs)
    results_dir = Path(results_dir) if results_dir is not None else None
    done = _load_done(results_dir, specs, resume) if results_dir is not None else {}
    todo = [i for i in range(len(specs)) if i not in done]
    if cost is not None:
        todo.sort(key=lambda i: -float(cost(specs[i])))       # stable: equal costs keep the spec order
    from tqdm import tqdm

    bar = tqdm(total=len(specs), initial=len(done), desc=desc, unit="task", file=sys.stderr,
               disable=not progress, dynamic_ncols=True)

    def finished(i, result):
        _save(results_dir, i, specs[i], result)
        done[i] = result
        bar.update(1)

    try:
        if todo:
            backend = backend_name(workers, ray_address)
            if backend == "serial":
                _run_serial(fn, specs, todo, finished)
            elif backend == "process":
                _run_processes(fn, specs, todo, finished, workers, retries)
            else:
                _run_ray(fn, specs, todo, finished, workers, ray_address, retries)
    finally:
        bar.close()
    return [done[i] for i in range(len(specs))]


def _run_serial(fn, specs, todo, finished) -> None:
    for i in todo:
        try:
            result = fn(specs[i])
        except Exception as exc:
            raise TaskError(i, specs[i], f"{type(exc).__name__}: {exc}") from exc
        finished(i, result)


#: one thread per worker for the numeric libraries (as Ray does for a 1-CPU task): workers, not threads, share the cores
_ONE_THREAD = {k: "1" for k in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS")}


def _one_thread() -> None:
    os.environ.update(_ONE_THREAD)          # before the task function's modules are imported in this worker


#: the modules the fork server imports once, so that a worker forked from it starts with them loaded
_PRELOAD = ["__main__", "numpy", "pkm_env", "pkm_env.envs", "planners", "baselines.parallel"]


def _start_forkserver(ctx, fn) -> None:
    """Start this process's fork server (once) with the project imported and one thread per library.

    Every pool's workers are then forked from it with ``numpy``, ``pkm_env``, ``planners`` and the task
    function's module already loaded (about a second less per worker than importing them); the
    one-thread settings (:data:`_ONE_THREAD`) are in the server's environment before it imports numpy.
    Nothing happens if the server already runs (its preload is fixed when it starts).
    """
    from multiprocessing import forkserver

    module = getattr(getattr(fn, "func", fn), "__module__", None)       # functools.partial: its function's
    ctx.set_forkserver_preload(_PRELOAD + ([module] if module and module not in _PRELOAD else []))
    saved = {k: os.environ.get(k) for k in _ONE_THREAD}
    os.environ.update(_ONE_THREAD)
    try:
        forkserver.ensure_running()
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _process_pool(workers: int, fn=None):
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    method = "forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn"
    ctx = mp.get_context(method)
    if method == "forkserver":
        _start_forkserver(ctx, fn)
    return ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_one_thread)


def _run_processes(fn, specs, todo, finished, workers: int, retries: int) -> None:
    """At most ``workers`` tasks in flight; when a worker dies, those tasks are retried in a fresh pool.

    A broken pool fails every task in flight, so the tasks in flight at a break are run again one at a time:
    a task counts a death (and is given up after ``retries`` more) only when its worker died while it ran
    alone, so the error names the task that kills its worker, not a neighbour.
    """
    from concurrent.futures import FIRST_COMPLETED, wait
    from concurrent.futures.process import BrokenProcessPool

    pending, inflight, attempts = list(todo), {}, dict.fromkeys(todo, 0)
    isolate = set()                          # tasks in flight when a pool broke: run alone to find the culprit
    pool = _process_pool(workers, fn)
    try:
        while pending or inflight:
            while pending and len(inflight) < workers:
                alone = pending[0] in isolate or any(j in isolate for j in inflight.values())
                if alone and inflight:
                    break
                i = pending.pop(0)
                inflight[pool.submit(fn, specs[i])] = i
                if alone:
                    break
            ready, _ = wait(inflight, return_when=FIRST_COMPLETED)
            lost = []
            for fut in ready:
                i = inflight.pop(fut)
                try:
                    result = fut.result()
                except BrokenProcessPool:
                    lost.append(i)
                    continue
                except Exception as exc:
                    raise TaskError(i, specs[i], f"{type(exc).__name__}: {exc}") from exc
                finished(i, result)
            if lost:                         # the pool is unusable: every task in flight goes again
                lost += list(inflight.values())
                inflight.clear()
                pool.shutdown(wait=True, cancel_futures=True)
                if len(lost) == 1:           # it ran alone: its own worker died
                    i = lost[0]
                    attempts[i] += 1
                    if attempts[i] > retries:
                        raise WorkerLostError(i, specs[i], attempts[i], "a worker process exited abruptly")
                else:                        # any of them may have killed the pool: each runs alone next
                    isolate.update(lost)
                pending = sorted(lost) + pending
                pool = _process_pool(workers, fn)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _call(fn, spec):
    """The Ray task: ``fn(spec)`` (``fn`` travels once through the object store)."""
    return fn(spec)


def _run_ray(fn, specs, todo, finished, workers: int, address: str, retries: int) -> None:
    """One Ray task per spec; Ray re-runs a task whose worker died (``max_retries``)."""
    try:
        import ray
    except ImportError as exc:
        raise ImportError("--ray needs Ray: pip install 'pkm-env[ray]'") from exc

    started, refs = False, {}
    if not ray.is_initialized():
        if address == LOCAL_RAY:             # the workers import this very checkout, as this process does
            root = str(Path(__file__).resolve().parents[1])
            path = os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH", "")) if p)
            ray.init(num_cpus=workers if workers > 1 else None, include_dashboard=False, log_to_driver=False,
                     runtime_env={"env_vars": {"PYTHONPATH": path}})
        else:
            ray.init(address=address, log_to_driver=False)
        started = True
    try:
        remote = ray.remote(num_cpus=1, max_retries=retries)(_call)
        fn_ref = ray.put(fn)
        refs = {remote.remote(fn_ref, specs[i]): i for i in todo}
        while refs:
            ready, _ = ray.wait(list(refs), num_returns=1)
            for ref in ready:
                i = refs.pop(ref)
                try:
                    result = ray.get(ref)
                except ray.exceptions.RayTaskError as exc:
                    cause = exc.cause if getattr(exc, "cause", None) is not None else exc
                    raise TaskError(i, specs[i], f"{type(cause).__name__}: {cause}") from exc
                except ray.exceptions.RayError as exc:     # worker or node died more than max_retries times
                    raise WorkerLostError(i, specs[i], retries + 1, f"{type(exc).__name__}: {exc}") from exc
                finished(i, result)
    finally:
        for ref in refs:                     # after an error: the tasks still queued or running are not needed
            ray.cancel(ref, force=True)
        if started:
            ray.shutdown()
