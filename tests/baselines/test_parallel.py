"""baselines.parallel: every backend gives the serial results in order; dead workers are retried; resume."""

import os
from functools import partial

import numpy as np
import pytest

from baselines.parallel import TaskError, WorkerLostError, fan_out


def _work(spec):
    """A deterministic task: a seeded draw, so a wrong pairing of spec and result shows."""
    seed, n = spec
    return {"seed": seed, "x": np.random.default_rng(seed).normal(size=n), "pid": os.getpid()}


def _die_once(spec, marker_dir):
    """Kill the worker process the first time task 2 runs (the marker file says it already died once)."""
    seed, _ = spec
    marker = os.path.join(marker_dir, f"died-{seed}")
    if seed == 2 and not os.path.exists(marker):
        open(marker, "w").close()
        os._exit(1)
    return _work(spec)


def _die_always(spec):
    if spec[0] == 1:
        os._exit(1)
    return _work(spec)


def _fail_on(spec, stop_file, log_dir):
    """Raise on task 3 while ``stop_file`` exists (the interruption); log every call."""
    open(os.path.join(log_dir, f"call-{spec[0]}-{len(os.listdir(log_dir))}"), "w").close()
    if spec[0] == 3 and os.path.exists(stop_file):
        raise RuntimeError("interrupted")
    return _work(spec)


SPECS = [(s, 3) for s in range(5)]


def _worker_setup(spec):
    import sys

    return os.environ.get("OPENBLAS_NUM_THREADS"), os.environ.get("OMP_NUM_THREADS"), "planners" in sys.modules


def _same(a, b):
    assert [r["seed"] for r in a] == [r["seed"] for r in b]
    for ra, rb in zip(a, b):
        np.testing.assert_array_equal(ra["x"], rb["x"])


def test_serial_is_the_loop():
    res = fan_out(_work, SPECS, progress=False)
    assert [r["seed"] for r in res] == list(range(5))
    for s, r in zip(range(5), res):       # independent: the draw made here
        np.testing.assert_array_equal(r["x"], np.random.default_rng(s).normal(size=3))
    assert {r["pid"] for r in res} == {os.getpid()}


def test_cost_starts_long_tasks_first_and_keeps_the_results_in_spec_order():
    started = []

    def work(spec):
        started.append(spec[0])
        return _work(spec)

    cost = {0: 1.0, 1: 3.0, 2: 2.0, 3: 3.0, 4: 0.5}
    res = fan_out(work, SPECS, progress=False, cost=lambda spec: cost[spec[0]])
    assert started == [1, 3, 2, 0, 4]                 # longest first, ties in spec order
    _same(res, fan_out(_work, SPECS, progress=False))


def test_processes_same_results_in_order(tmp_path):
    res = fan_out(_work, SPECS, workers=2, progress=False, results_dir=tmp_path / "r")
    _same(res, fan_out(_work, SPECS, progress=False))
    assert os.getpid() not in {r["pid"] for r in res}
    assert sorted(p.name for p in (tmp_path / "r").iterdir()) == [f"{i:06d}.pkl" for i in range(5)]


def test_process_workers_run_single_threaded_with_the_project_loaded():
    """The workers are forked from a server started with one thread per library and the project imported
    (so a worker starts in well under a second); this process's environment is left as it was."""
    before = {k: os.environ.get(k) for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")}
    assert fan_out(_worker_setup, [0, 1], workers=2) == [("1", "1", True)] * 2
    assert {k: os.environ.get(k) for k in before} == before


def test_processes_retry_a_dead_worker(tmp_path):
    res = fan_out(partial(_die_once, marker_dir=str(tmp_path)), SPECS, workers=2, progress=False)
    assert (tmp_path / "died-2").exists()
    _same(res, fan_out(_work, SPECS, progress=False))


def test_processes_give_up_after_retries():
    with pytest.raises(WorkerLostError, match=r"task 1 .* died 2 times"):
        fan_out(_die_always, SPECS, workers=2, retries=1, progress=False)


def test_task_error_names_the_task(tmp_path):
    stop = tmp_path / "stop"
    stop.touch()
    (tmp_path / "log").mkdir()
    fn = partial(_fail_on, stop_file=str(stop), log_dir=str(tmp_path / "log"))
    with pytest.raises(TaskError, match=r"task 3 \(\(3, 3\)\) failed: RuntimeError: interrupted"):
        fan_out(fn, SPECS, progress=False)


@pytest.mark.parametrize("workers", [1, 2])
def test_resume_runs_only_the_missing_tasks(tmp_path, workers):
    stop, log, results = tmp_path / "stop", tmp_path / "log", tmp_path / "results"
    stop.touch()
    log.mkdir()
    fn = partial(_fail_on, stop_file=str(stop), log_dir=str(log))
    with pytest.raises(TaskError):
        fan_out(fn, SPECS, workers=workers, results_dir=results, progress=False)
    saved = {p.name for p in results.glob("*.pkl")}
    assert "000003.pkl" not in saved and saved
    stop.unlink()
    for p in log.iterdir():
        p.unlink()
    res = fan_out(fn, SPECS, workers=workers, results_dir=results, resume=True, progress=False)
    _same(res, fan_out(_work, SPECS, progress=False))
    rerun = sorted(int(p.name.split("-")[1]) for p in log.iterdir())
    assert rerun == sorted(set(range(5)) - {int(n[:6]) for n in saved})


def test_resume_refuses_other_tasks(tmp_path):
    fan_out(_work, SPECS, results_dir=tmp_path, progress=False)
    with pytest.raises(ValueError, match="another task"):
        fan_out(_work, [(s, 4) for s in range(5)], results_dir=tmp_path, resume=True, progress=False)


def test_fresh_run_clears_old_results(tmp_path):
    fan_out(_work, SPECS, results_dir=tmp_path, progress=False)
    res = fan_out(_work, [(s, 4) for s in range(5)], results_dir=tmp_path, progress=False)
    assert all(r["x"].shape == (4,) for r in res)


def test_bad_arguments():
    with pytest.raises(ValueError, match="workers must be an integer >= 1"):
        fan_out(_work, SPECS, workers=0)
    with pytest.raises(ValueError, match="resume needs a results_dir"):
        fan_out(_work, SPECS, resume=True)


def test_ray_same_results_and_retry(ray_local, tmp_path):
    res = fan_out(_work, SPECS, ray_address="local", progress=False, results_dir=tmp_path / "r")
    _same(res, fan_out(_work, SPECS, progress=False))
    assert os.getpid() not in {r["pid"] for r in res}
    res = fan_out(partial(_die_once, marker_dir=str(tmp_path)), SPECS, ray_address="local", progress=False)
    assert (tmp_path / "died-2").exists()
    _same(res, fan_out(_work, SPECS, progress=False))


def test_ray_task_error(ray_local, tmp_path):
    stop = tmp_path / "stop"
    stop.touch()
    (tmp_path / "log").mkdir()
    with pytest.raises(TaskError, match="task 3"):
        fan_out(partial(_fail_on, stop_file=str(stop), log_dir=str(tmp_path / "log")), SPECS, ray_address="local",
                progress=False)
