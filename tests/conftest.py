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
