"""The ``pkm`` console script lives in the top layer (:mod:`training.cli`): its entry point and sub-commands."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

import training.cli
from training.cli import COMMANDS, build_parser, main

ROOT = Path(__file__).resolve().parents[2]


def test_the_console_script_points_at_training_cli():
    scripts = re.search(r"\[project\.scripts\]\n(.*?)\n\[", (ROOT / "pyproject.toml").read_text(), re.S).group(1)
    assert scripts.strip() == 'pkm = "training.cli:main"'
    assert training.cli.main is main


def test_every_sub_command_is_registered_from_training_cli():
    assert sorted(COMMANDS) == ["compile", "crosscheck", "demos", "evaluate", "export", "info", "leaderboard", "plan",
                                "render", "report", "robustness", "train"]
    assert all(module == f"training.cli.{name}" for name, (module, _) in COMMANDS.items())
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    assert sorted(sub.choices) == sorted(COMMANDS)


def test_python_dash_m_runs_the_same_cli():
    out = subprocess.run([sys.executable, "-m", "training.cli", "--version"], cwd=ROOT, capture_output=True,
                         text=True, check=True)
    assert out.stdout.startswith("pkm-env ")


def test_only_the_chosen_sub_command_is_loaded():
    code = ("import sys\nfrom training.cli import main\nmain(['info', '--json'])\n"
            "print(sorted(m for m in ('planners', 'baselines', 'training.report', 'training.cli.evaluate') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == "[]"


def test_no_command_prints_help_and_returns_2(capsys):
    assert main([]) == 2
    assert "COMMAND" in capsys.readouterr().out


def test_bad_input_is_a_one_line_error(capsys):
    assert main(["evaluate", "--planner", "nonsense", "--task", "rotate-singular"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pkm evaluate: error: --planner 'nonsense'") and err.count("\n") == 1


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_each_sub_command_has_help(name, capsys):
    with pytest.raises(SystemExit) as exc:
        main([name, "--help"])
    assert exc.value.code == 0 and f"usage: pkm {name}" in capsys.readouterr().out


def test_pkm_compile_calls_each_kernel_group_and_checks_its_workers(capsys):
    from training.cli.compile import compile_group, kernels

    names = [what for what, _ in kernels()]
    assert len(names) == len(set(names)) and {"IKR flow", "lookahead shield", "task start search"} <= set(names)
    what, seconds = compile_group("IKR flow")
    assert what == "IKR flow" and seconds >= 0.0
    assert main(["compile", "--workers", "0"]) == 2
    assert "--workers must be an integer >= 1" in capsys.readouterr().err
