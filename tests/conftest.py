import os

import numpy as np
import pytest

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("MPLBACKEND", "Agg")

import pkm_env  # noqa: E402


@pytest.fixture
def robot():
    return pkm_env.Robot()


@pytest.fixture
def links_only():
    return pkm_env.Robot(pkm_env.RobotParams.links_only())


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
