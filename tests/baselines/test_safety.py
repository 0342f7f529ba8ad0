import numpy as np
import pytest

from baselines.safety import StrokeGuard


def _obs(zeta, v0, zeta_max=0.3, v_max=0.17):
    o = np.zeros(32)
    o[0:3] = np.asarray(zeta) / zeta_max
    o[3:6] = np.asarray(v0) / v_max
    return o


def test_guard_passes_commands_inside_the_stroke_and_stops_at_the_end():
    g = StrokeGuard(margin_m=1e-4, brake_acc=1.0)
    a = np.array([0.5, -0.5, 0.2], np.float32)
    np.testing.assert_array_equal(g(_obs([0.0, 0.1, -0.1], [0.0, 0.0, 0.0]), a), a)
    # simulate the env's linear ramp: commands that push out never take zeta past zeta_max - margin
    zeta, v0 = np.array([0.25, -0.25, 0.0]), np.zeros(3)
    for _ in range(300):
        v1 = g(_obs(zeta, v0), np.array([1.0, -1.0, 1.0])) * 0.17
        zeta = zeta + 0.01 * 0.5 * (v0 + v1)
        v0 = v1
        assert np.all(np.abs(zeta) <= 0.3 - 1e-4 + 1e-7)      # float32 actions: round-off only
    assert zeta[0] > 0.299 and zeta[1] < -0.299            # and it does get there
    # the braking curve: |v| <= sqrt(2 a d) towards the end
    d = 0.3 - 1e-4 - 0.29
    v = g(_obs([0.29, 0, 0], [0, 0, 0]), np.array([1.0, 0, 0]))[0] * 0.17
    assert v == pytest.approx(np.sqrt(2 * 1.0 * d), rel=1e-6)


def test_guard_rejects_bad_settings():
    with pytest.raises(ValueError, match="brake_acc"):
        StrokeGuard(brake_acc=0.0)
