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


#: the paper's methods, judged on their own motion in the findings (the project's planners on what they certify)
PAPER_METHODS = ("truncated", "ikr", "ddp")


@pytest.fixture
def native_plan():
    """native_plan(name, task_id) -> (robot, task, motion): the paper's method's own motion (before env
    actions: the env's velocity command cannot exceed the speed limit the high-gain IKR exceeds), or the
    executed plan of the project's planners (``ddp-effort``, ``optimal``, ``mpc``: what they certify)."""
    def get(name, task_id):
        robot, task, res = _plan(name, task_id)
        return robot, task, res.native if name in PAPER_METHODS else res
    return get
