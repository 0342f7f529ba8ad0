"""The branch-keeping choice between an ensemble's members (issue 27, item 2)."""

import gymnasium as gym
import numpy as np

from baselines.policies import load_policy
from training.evaluate import trained_env_kwargs
from training.experiments.mode_averaging import ENSEMBLE, BranchKeeping, members


def test_members_alone_and_the_branch_keeping_choice():
    ens = load_policy(ENSEMBLE)
    env = gym.make("pkm_env/Redundant3PRRR-v0", **(trained_env_kwargs(ens.meta) | {"task": "line-singular"}))
    obs, _ = env.reset(seed=0)
    m0, m1 = members(ens)
    a0, a1 = m0.predict(obs)[0], m1.predict(obs)[0]
    np.testing.assert_allclose((a0.astype(float) + a1) / 2, ens.predict(obs)[0], atol=1e-6)   # the mean is the ensemble
    always = BranchKeeping(ens, tol=-1.0)          # never "agree": after the first step, one member's action
    np.testing.assert_allclose(always.predict(obs)[0], ens.predict(obs)[0], atol=1e-6)          # first step: mean
    for _ in range(20):
        obs, *_ = env.step(always.prev)
        a = always.predict(obs)[0]
        b0, b1 = m0.predict(obs)[0], m1.predict(obs)[0]
        assert np.array_equal(a, b0) or np.array_equal(a, b1)
    agree = BranchKeeping(ens, tol=10.0)           # always "agree": the mean
    agree.reset()
    np.testing.assert_allclose(agree.predict(obs)[0], ens.predict(obs)[0], atol=1e-6)
