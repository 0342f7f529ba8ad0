"""pkm demos --workers / --ray / --resume: the same dataset as the serial run, every array equal."""

import os
import signal
import threading
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("minari")

from baselines.demonstrations import find_dataset  # noqa: E402
from baselines.recording import PARTIAL_DIR  # noqa: E402
from training.cli import main  # noqa: E402

#: wall-time columns: the only ones that differ between two runs (serial or not)
TIMING = {"planning_time_s"}
ARGS = ["demos", "--expert", "ikr", "--task", "random", "--episodes", "4", "--seed", "5", "--noise", "0.1",
        "--noisy-copies", "1", "--no-progress"]


def _episodes(root):
    import minari

    ds = minari.MinariDataset(find_dataset(root))
    return list(ds.iterate_episodes()), ds.storage.get_episode_metadata(list(range(ds.total_episodes)))


def _assert_same(a, b):
    (ea, ma), (eb, mb) = _episodes(a), _episodes(b)
    assert len(ea) == len(eb) == 8
    assert [m["options"] for m in ma] == [m["options"] for m in mb]
    for x, y in zip(ea, eb):
        for f in ("observations", "actions", "rewards", "terminations", "truncations"):
            np.testing.assert_array_equal(getattr(x, f), getattr(y, f), err_msg=f)
        assert set(x.infos) == set(y.infos)
        for k in set(x.infos) - TIMING:
            np.testing.assert_array_equal(np.asarray(x.infos[k]), np.asarray(y.infos[k]), err_msg=k)


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    assert main(ARGS + ["--out", str(out)]) == 0
    eps, meta = _episodes(out)
    # the noisy copy differs from the clean run of its task, and the labels stay the clean expert's
    assert [m["options"]["task_seed"] for m in meta] == [5, 5, 6, 6, 7, 7, 8, 8]
    assert not np.array_equal(eps[0].actions, eps[1].actions)
    assert np.all(eps[0].infos["noise_std"][1:] == 0) and np.all(eps[1].infos["noise_std"][1:] == 0.1)
    return out


def test_two_processes_give_the_serial_dataset(serial, tmp_path):
    assert main(ARGS + ["--out", str(tmp_path), "--workers", "2"]) == 0
    _assert_same(serial, tmp_path)
    assert not (tmp_path / PARTIAL_DIR).exists()


def _parent(pid: int) -> int:
    stat = Path(f"/proc/{pid}/stat").read_text()
    return int(stat[stat.rindex(")") + 2:].split()[1])


def _ours(pid: int) -> bool:
    """Whether ``pid`` descends from this process (this test's Ray, not another test process's)."""
    me = os.getpid()
    try:
        while pid > 1:
            pid = _parent(pid)
            if pid == me:
                return True
    except (OSError, ValueError, IndexError):
        return False
    return False


def _kill_one_ray_worker(stop, killed):
    """Kill one of this process's Ray workers while it runs a task (polled every 5 ms); its pid into ``killed``."""
    while not stop.is_set():
        for proc in Path("/proc").glob("[0-9]*"):
            try:
                cmd = (proc / "cmdline").read_bytes()
            except OSError:
                continue
            if cmd.startswith(b"ray::_call") and _ours(int(proc.name)):   # Ray's title of a worker in fan_out's task
                try:
                    os.kill(int(proc.name), signal.SIGKILL)
                except ProcessLookupError:                 # it finished its task and went in between
                    continue
                killed.append(int(proc.name))
                return
        stop.wait(0.005)


def test_ray_gives_the_serial_dataset_even_when_a_worker_is_killed(serial, tmp_path, ray_local):
    if not Path("/proc").is_dir():
        pytest.skip("finds the Ray worker through /proc (Linux)")
    stop, killed = threading.Event(), []
    killer = threading.Thread(target=_kill_one_ray_worker, args=(stop, killed), daemon=True)
    killer.start()
    try:
        assert main(ARGS + ["--out", str(tmp_path), "--ray"]) == 0
    finally:
        stop.set()
        killer.join()
    assert killed, "no Ray worker was running a task to kill"
    _assert_same(serial, tmp_path)


def test_resume_after_an_interruption(serial, tmp_path, monkeypatch, ray_local):
    import baselines.rollout as rollout

    calls, real = [], rollout.run_episode

    def interrupted(*args, **kwargs):
        calls.append(1)
        if len(calls) == 5:                    # the third task's clean run: two tasks are on disk
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(rollout, "run_episode", interrupted)
    with pytest.raises(KeyboardInterrupt):
        main(ARGS + ["--out", str(tmp_path)])
    # two tasks on disk (which two: the fan-out starts the longest paths first)
    assert len(list((tmp_path / PARTIAL_DIR).glob("*.pkl"))) == 2
    monkeypatch.setattr(rollout, "run_episode", real)
    assert main(ARGS + ["--out", str(tmp_path)]) == 2          # not without --resume (or --force)
    assert main(ARGS + ["--out", str(tmp_path), "--resume", "--ray"]) == 0
    _assert_same(serial, tmp_path)
