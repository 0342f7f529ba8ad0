import os

import numpy as np
import pytest

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("MPLBACKEND", "Agg")

import pkm_env  # noqa: E402

#: ci_strict: under CI=true a skip fails (.ci/run installs every extra); pytester: to test that plugin
pytest_plugins = ["tests.ci_strict", "pytester"]


@pytest.fixture
def robot():
    return pkm_env.Robot()


@pytest.fixture
def links_only():
    return pkm_env.Robot(pkm_env.RobotParams.links_only())


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture(scope="session")
def ray_local():
    """One local Ray instance with 2 CPUs for the whole session (extra ``ray``); the tests' modules importable."""
    ray = pytest.importorskip("ray")
    if not ray.is_initialized():
        root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
        path = os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH", "")) if p)
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
                 runtime_env={"env_vars": {"PYTHONPATH": path}})
    yield ray
    ray.shutdown()


@pytest.fixture(scope="session")
def _pkm_cache_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("pkm-env-cache")


@pytest.fixture(autouse=True)
def _isolated_pkm_cache(_pkm_cache_dir, monkeypatch):
    """The task bank (and any other pkm-env cache) in a folder of this test session, never the user's cache."""
    monkeypatch.setenv("PKM_ENV_CACHE_DIR", str(_pkm_cache_dir))


#: the modules run first, in this order: those on Ray (one worker's share of ``pytest -n 2 --dist worksteal``
#: begins with them, so one worker starts Ray, not both: a local Ray costs ~5 s to start and ~6 % of a core
#: while it lives), then the longest (``pytest --durations``: 10-130 s each). worksteal splits the tests in
#: collection order and a worker whose share runs out takes from the other's, so what is left at the end is
#: short tests and the two workers end together. Only the order changes, never what runs.
RUN_FIRST = ("planners/test_determinism.py", "baselines/test_demonstrations_fan_out.py",
                 "baselines/test_parallel.py", "training/test_evaluate_fan_out.py", "training/test_report_fan_out.py",
                 "planners/test_one_judge.py", "training/test_rl_zoo.py", "training/test_readme_block.py",
                 "pkm_env/test_start_search.py", "training/test_zoo_evals.py", "pkm_env/test_evaluator.py",
                 "training/test_report.py", "planners/test_plan_from_state.py", "training/test_robust_suite.py")


def pytest_collection_modifyitems(config, items):
    """Tests of :data:`RUN_FIRST` ahead of the rest (stable: each group keeps its collection order)."""
    rank = {name: i for i, name in enumerate(RUN_FIRST)}

    def key(item):
        rel = item.nodeid.split("::")[0].removeprefix("tests/")
        return rank.get(rel, len(rank))

    items.sort(key=key)
