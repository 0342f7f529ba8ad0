"""render_mode="human": a real pygame-ce window (SDL's dummy video driver here) showing the rgb_array frame."""

import gymnasium as gym
import numpy as np
import pytest

from pkm_env.envs import ENV_ID
from pkm_env.envs.redundant_3prrr import Redundant3PRRR

pygame = pytest.importorskip("pygame")


def test_human_mode_shows_the_rgb_array_frames_in_a_window():
    from pkm_env.envs.rendering import HEIGHT, WIDTH

    env = gym.make(ENV_ID, task="line-singular", render_mode="human")
    ref = Redundant3PRRR(task="line-singular", render_mode="rgb_array")
    env.reset(seed=0)
    ref.reset(seed=0)
    assert pygame.display.get_init()                                   # reset drew the first frame
    window = pygame.display.get_surface()
    assert window.get_size() == (WIDTH, HEIGHT)
    assert pygame.display.get_caption()[0] == "pkm_env/Redundant3PRRR-v0"
    rng = np.random.default_rng(0)
    for _ in range(5):
        a = rng.uniform(-0.3, 0.3, 3).astype(np.float32)
        env.step(a)                                                    # each step draws a frame
        ref.step(a)
        shown = np.transpose(pygame.surfarray.array3d(pygame.display.get_surface()), (1, 0, 2))
        np.testing.assert_array_equal(shown, ref.render())
    assert env.render() is None
    assert len(np.unique(shown.reshape(-1, 3), axis=0)) > 4               # the robot, not a blank window
    env.close()
    assert not pygame.display.get_init()
    env2 = Redundant3PRRR(task="rotate-singular", render_mode="human")    # a second window after a close
    env2.reset(seed=1)
    assert pygame.display.get_surface().get_size() == (WIDTH, HEIGHT)
    env2.close()
