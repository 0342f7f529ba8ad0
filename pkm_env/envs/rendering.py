"""pygame-ce drawing of the 3PRRR: guides, chains, end-effector, path, time, rigidity and effort bars.

``rgb_array`` draws on an off-screen ``pygame.Surface`` (no display, no SDL video driver needed);
``human`` opens a window (a real pygame-ce display; ``tests/pkm_env/test_rendering.py`` runs it under SDL's
dummy video driver, ``SDL_VIDEODRIVER=dummy``, and checks that the window shows the ``rgb_array`` frames).
Needs the ``render`` extra: ``pip install "pkm-env[render]"``.
"""

from __future__ import annotations

import os

import numpy as np

from .. import kinematics
from ..errors import InvalidInputError
from ..evaluator import quintic_path

__all__ = ["Renderer", "WIDTH", "HEIGHT"]

WIDTH, HEIGHT = 480, 540          #: [px] frame size (the robot in the top 480 x 480, bars below)
_SCALE = 400.0                    #: [px/m]
_BG, _GUIDE, _PATH = (255, 255, 255), (150, 150, 150), (120, 170, 255)
_LINK2, _LINK3, _EE = (30, 60, 200), (20, 150, 60), (240, 140, 20)
_OK, _BAD, _LIMIT = (40, 170, 70), (220, 40, 40), (0, 0, 0)


def _import_pygame():
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    try:
        import pygame
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise ImportError('rendering needs pygame-ce: pip install "pkm-env[render]"') from exc
    return pygame


class Renderer:
    """Draws one env of a :class:`pkm_env.envs._core.Core`.

    Parameters
    ----------
    params : RobotParams
    mode : {"rgb_array", "human"}
    fps : int
        Frame rate of the ``human`` window.

    """

    def __init__(self, params, mode: str, fps: int):
        if mode not in ("rgb_array", "human"):
            raise InvalidInputError(f"render mode must be 'rgb_array' or 'human', got {mode!r}")
        self.pygame = _import_pygame()
        self.params, self.mode, self.fps = params, mode, fps
        self.surface = self.pygame.Surface((WIDTH, HEIGHT))
        self.window = self.clock = None
        self._fonts = None

    def _px(self, xy):
        xy = np.asarray(xy, dtype=float)
        return np.stack([WIDTH / 2 + _SCALE * xy[..., 0], WIDTH / 2 - _SCALE * xy[..., 1]], axis=-1)

    def render(self, core, i: int):
        """Draw env ``i``; returns an (H, W, 3) uint8 array (``rgb_array``) or None (``human``)."""
        pg, p, s = self.pygame, self.params, self.surface
        s.fill(_BG)
        draw = pg.draw
        # guides over the stroke
        o, d = p.guide_origins, p.guide_directions
        for a, b in zip(self._px(o - p.zeta_max * d), self._px(o + p.zeta_max * d)):
            draw.line(s, _GUIDE, a, b, 6)
        task = core.tasks[i]
        if task is None:
            return self._finish()
        # the path, and the pose now
        ts = np.linspace(0.0, task.duration, 60)
        Xp, _, _ = quintic_path(core.X0[i], core.dX[i], np.asarray(core.T[i]), ts)
        pts = self._px(Xp[:, :2])
        if np.ptp(pts, axis=0).max() >= 1.0:
            draw.lines(s, _PATH, False, pts.tolist(), 2)
        t = float(core.step_idx[i] * core.dt)
        X, _, _ = quintic_path(core.X0[i], core.dX[i], np.asarray(core.T[i]), np.array([t]))
        X, zeta = X[0], core.zeta[i]
        theta, _ = kinematics.inverse_kinematics(p, X, zeta, on_unreachable="nan")
        A, B, C = kinematics.chain_points(p, X, zeta, np.nan_to_num(theta))
        A, B, C = self._px(A), self._px(B), self._px(C)
        for j in range(3):
            if np.isfinite(theta[j]):
                draw.line(s, _LINK2, A[j], B[j], 5)
                draw.line(s, _LINK3, B[j], C[j], 5)
            draw.rect(s, (60, 60, 60), pg.Rect(A[j][0] - 7, A[j][1] - 7, 14, 14))
            draw.circle(s, (0, 0, 0), B[j], 4)
        draw.polygon(s, _EE, C.tolist())
        draw.circle(s, (0, 0, 0), self._px(X[:2]), 3)
        # bars: rigidity, then the six effort ratios (limit line at 1.0), labelled
        y0 = WIDTH + 8
        kappa = float(core.kappa[i])
        self._text(f"t = {t:.2f} s of {task.duration:.2f} s", (10, 8))
        self._text(f"rigidity {kappa:.2f}", (12, y0 - 4), small=True)
        for j, name in enumerate(("tau1", "tau2", "tau3", "F1", "F2", "F3")):
            self._text(name, (152 + j * 52, y0 - 4), small=True)
        draw.rect(s, (220, 220, 220), pg.Rect(10, y0, 120, 40))
        color = _OK if kappa >= core.rigidity_threshold else _BAD
        draw.rect(s, color, pg.Rect(10, y0 + 40 - int(40 * kappa), 120, int(40 * kappa)))
        for j, r in enumerate(np.asarray(core.ratio[i])):
            x = 150 + j * 52
            hgt = int(26 * min(float(r), 1.5))
            draw.rect(s, (220, 220, 220), pg.Rect(x, y0, 40, 40))
            draw.rect(s, _OK if r <= 1.0 else _BAD, pg.Rect(x, y0 + 40 - hgt, 40, hgt))
            draw.line(s, _LIMIT, (x, y0 + 40 - 26), (x + 40, y0 + 40 - 26), 1)
        return self._finish()

    def _text(self, text: str, xy, small: bool = False):
        """Draw ``text`` at ``xy`` [px] (top left) with pygame's default font; nothing if fonts are unavailable."""
        pg = self.pygame
        if self._fonts is None:
            try:
                pg.font.init()
                self._fonts = (pg.font.Font(None, 22), pg.font.Font(None, 16))
            except Exception:  # pragma: no cover - a pygame build without its font module
                self._fonts = ()
        if self._fonts:
            label = self._fonts[1 if small else 0].render(text, True, (40, 40, 40))
            self.surface.blit(label, (int(xy[0]), int(xy[1]) - (label.get_height() if small else 0)))

    def _finish(self):
        pg = self.pygame
        if self.mode == "rgb_array":
            return np.transpose(pg.surfarray.array3d(self.surface), (1, 0, 2)).copy()
        if self.window is None:
            pg.init()
            pg.display.init()
            self.window = pg.display.set_mode((WIDTH, HEIGHT))
            pg.display.set_caption("pkm_env/Redundant3PRRR-v0")
            self.clock = pg.time.Clock()
        self.window.blit(self.surface, (0, 0))
        pg.event.pump()
        pg.display.flip()
        self.clock.tick(self.fps)
        return None

    def close(self):
        """Close the window (if one was opened)."""
        if self.window is not None:
            self.pygame.display.quit()
            self.window = None
