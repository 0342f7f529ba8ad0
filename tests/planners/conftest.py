import functools

import pytest

import pkm_env
import planners


@functools.lru_cache(maxsize=None)
def _plan(name, task_id):
    robot = pkm_env.Robot()
    task = pkm_env.make_task(task_id, robot=robot)
    return robot, task, planners.plan(name, robot, task)


@pytest.fixture
def planned():
    """planned(name, task_id) -> (robot, task, PlanResult), computed once per session."""
    return _plan
