"""The env's docstring tables against the code: observation rows and bounds, arguments and defaults, weights."""

import ast
import inspect
import pathlib
import re

import numpy as np

from pkm_env.envs import _core
from pkm_env.envs.redundant_3prrr import Redundant3PRRR
from pkm_env.envs.vector import Redundant3PRRRVectorEnv

DOC = inspect.getdoc(Redundant3PRRR)
ROOT = pathlib.Path(__file__).resolve().parents[2]


def table(section: str, text: str = DOC):
    """Rows (lists of cell strings) of the first Markdown table after the heading ``## section``."""
    part = text.split(f"## {section}\n", 1)[1].split("\n## ", 1)[0]
    lines = [ln.strip() for ln in part.splitlines() if ln.strip().startswith("|")]
    rows = [[c.strip() for c in ln.strip("|").split("|")] for ln in lines]
    assert set(rows[1][0]) <= set("-: "), "second row must be the header separator"
    return rows[0], rows[2:]


def test_observation_table_matches_space():
    env = Redundant3PRRR()
    header, rows = table("Observation Space")
    assert header == ["Num", "Observation", "Unit", "Min", "Max"]
    assert len(rows) == env.observation_space.shape[0] == _core.OBS_SIZE
    assert [int(r[0]) for r in rows] == list(range(len(rows)))
    np.testing.assert_array_equal(np.float32([float(r[3]) for r in rows]), env.observation_space.low)
    np.testing.assert_array_equal(np.float32([float(r[4]) for r in rows]), env.observation_space.high)
    assert all(r[2] for r in rows), "every row needs a unit"


def test_action_table_matches_space():
    env = Redundant3PRRR()
    header, rows = table("Action Space")
    assert "Unit" in header
    assert len(rows) == env.action_space.shape[0]
    np.testing.assert_array_equal([float(r[3]) for r in rows], env.action_space.low)
    np.testing.assert_array_equal([float(r[4]) for r in rows], env.action_space.high)


def test_argument_table_matches_signature():
    header, rows = table("Arguments")
    assert header == ["Name", "Default", "Unit", "Description"]
    params = inspect.signature(Redundant3PRRR.__init__).parameters
    documented = {r[0].strip("`"): ast.literal_eval(r[1].strip("`")) for r in rows}
    actual = {k: p.default for k, p in params.items() if k != "self"}
    assert list(documented) == list(actual)
    assert documented == actual
    # the vector env shares every argument and default (it has no crosscheck, and no model error, observation
    # noise or action delay: pkm_env.envs.realism is the single env's)
    vparams = inspect.signature(Redundant3PRRRVectorEnv.__init__).parameters
    single_only = ("crosscheck", "model_error", "observation_noise", "action_delay")
    for k, v in actual.items():
        if k not in single_only:
            assert vparams[k].default == v, k
    assert not set(single_only) & set(vparams)


def test_reward_table_matches_weights():
    header, rows = table("Rewards")
    weights = {r[0].strip("`").removeprefix("reward_"): float(r[3]) for r in rows}
    assert weights == _core.DEFAULT_REWARD_WEIGHTS
    env = Redundant3PRRR()
    env.reset(seed=0)
    info = env.step(np.zeros(3, np.float32))[4]
    assert {k for k in info if k.startswith("reward_")} == {r[0].strip("`") for r in rows}
    _, cost_rows = table("Cost")
    assert {r[0].strip("`") for r in cost_rows} | {"cost"} <= set(info)


def test_docs_page_repeats_the_tables():
    page = (ROOT / "docs" / "environment.md").read_text()
    for section in ("Observation Space", "Action Space", "Rewards", "Cost", "Arguments"):
        assert table(section, page) == table(section), section
    assert re.search(r"pkm_env/Redundant3PRRR-v0", page)


def test_docs_page_horizon_table_matches_its_bounds():
    from pkm_env.envs.observations import HORIZON_SAMPLES, horizon_bounds

    header, rows = table("Observation Space, horizon set", (ROOT / "docs" / "environment.md").read_text())
    assert header == ["Num", "Observation", "Unit", "Min", "Max"]
    lo, hi = [], []
    for r in rows:                               # "46-48" spans three entries
        a, _, b = r[0].partition("-")
        span = int(b or a) - int(a) + 1
        lo += [float(r[3])] * span
        hi += [float(r[4])] * span
    first = int(rows[0][0].partition("-")[0])
    assert first == _core.OBS_SIZE + 11
    np.testing.assert_array_equal(np.float32(lo), horizon_bounds()[0])
    np.testing.assert_array_equal(np.float32(hi), horizon_bounds()[1])
    assert f"k = 1..{HORIZON_SAMPLES}" in (ROOT / "docs" / "environment.md").read_text()
    assert Redundant3PRRR(observation="horizon").observation_space.shape == (first + len(lo),)
