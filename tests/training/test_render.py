"""``pkm render``: the env's frames of an episode written as a GIF (and refused where they should be)."""

import numpy as np
import pytest

from pkm_env.errors import InvalidInputError
from training.cli import main as pkm
from training.render import render_episode, write_animation

pytest.importorskip("pygame")
imageio = pytest.importorskip("imageio.v2")


def test_render_a_planner_episode_as_a_gif(tmp_path, capsys):
    frames, ep = render_episode("ikr", "rotate-singular", every=50)
    assert len(frames) == 1 + 3 and len(ep) == 150                # the reset frame, steps 50, 100, 150
    assert all(f.shape == (540, 480, 3) and f.dtype == np.uint8 for f in frames)
    assert not np.array_equal(frames[0], frames[-1])              # the robot moved
    out = tmp_path / "ikr.gif"
    assert pkm(["render", "ikr", "--task", "rotate-singular", "--out", str(out), "--every", "50"]) == 0
    back = imageio.mimread(out)
    assert len(back) == 4 and back[0].shape[:2] == (540, 480)
    assert "4 frames of 150 steps" in capsys.readouterr().out
    before = out.read_bytes()
    assert pkm(["render", "ikr", "--task", "rotate-singular", "--out", str(out)]) == 2   # kept without --force
    assert out.read_bytes() == before


def test_bad_output_and_arguments(tmp_path):
    with pytest.raises(InvalidInputError, match=".gif or .mp4"):
        write_animation(tmp_path / "x.png", [np.zeros((4, 4, 3), np.uint8)])
    with pytest.raises(InvalidInputError, match="every"):
        render_episode("ikr", "rotate-singular", every=0)
