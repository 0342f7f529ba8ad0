"""The CI plugin (:mod:`tests.ci_strict`): under ``CI=true`` a skip for a missing module fails; otherwise it skips."""

import pytest

from tests import ci_strict

SKIPPING = {
    "test_module_level": "import pytest\npytest.importorskip('pkm_no_such_extra')\n\ndef test_never():\n    pass\n",
    "test_inside": ("import pytest\n\n"
                    "def test_importorskip():\n    pytest.importorskip('pkm_no_such_extra')\n\n"
                    "@pytest.mark.skipif(True, reason='needs pkm_no_such_extra (extra fast)')\n"
                    "def test_skipif():\n    pass\n\n"
                    "@pytest.fixture\ndef extra():\n    pytest.skip('pkm_no_such_extra is not installed')\n\n"
                    "def test_fixture_skips(extra):\n    pass\n\n"
                    "@pytest.mark.xfail(strict=True, raises=AssertionError, reason='known')\n"
                    "def test_xfail():\n    assert False\n\n"
                    "def test_passes():\n    pass\n"),
}


def _run(pytester, monkeypatch, ci):
    if ci is None:
        monkeypatch.delenv("CI", raising=False)
    else:
        monkeypatch.setenv("CI", ci)
    pytester.makepyfile(**SKIPPING)
    return pytester.runpytest("-p", "no:cacheprovider", "-rA", "--continue-on-collection-errors", plugins=[ci_strict])


@pytest.mark.parametrize("ci", ["true", "1", "TRUE"])
def test_skips_fail_under_ci(pytester, monkeypatch, ci):
    result = _run(pytester, monkeypatch, ci)
    result.assert_outcomes(passed=1, failed=1, xfailed=1, errors=3)   # errors: the module and the two setup skips
    result.stdout.fnmatch_lines(["*skipped under CI=true*pkm_no_such_extra*"])
    assert result.ret == pytest.ExitCode.TESTS_FAILED


@pytest.mark.parametrize("ci", [None, "", "false", "0"])
def test_skips_stay_skips_without_ci(pytester, monkeypatch, ci):
    result = _run(pytester, monkeypatch, ci)
    result.assert_outcomes(passed=1, skipped=4, xfailed=1)
    assert result.ret == pytest.ExitCode.OK


def test_a_module_skip_stops_the_ci_run(pytester, monkeypatch):
    """Without ``--continue-on-collection-errors`` (as in ``.ci/run``) the failed collection interrupts the run."""
    monkeypatch.setenv("CI", "true")
    pytester.makepyfile(**SKIPPING)
    result = pytester.runpytest("-p", "no:cacheprovider", plugins=[ci_strict])
    assert result.ret == pytest.ExitCode.INTERRUPTED
    result.stdout.fnmatch_lines(["*ERROR collecting test_module_level.py*", "*skipped under CI=true*"])
