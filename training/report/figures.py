"""PNG figures of the comparison report (matplotlib, Agg backend, fixed pixel sizes).

Each function draws one figure from arrays already computed (no planning, no scoring here) and saves it
to a PNG of exactly the size in :data:`FIGURE_SIZES_PX`. The figures follow the paper: the workspace with
the plain 3RRR's singularity locus (Fig. 3a), the actuator efforts against their limits (Fig. 4), zeta(t)
of the global optimisation against its IKR reference (Fig. 5), plus rigidity over time and the pose
error under the -0.3 N m disturbance.
"""

from __future__ import annotations

import numpy as np

from pkm_env import kinematics as kin
from pkm_env.evaluator import chain_angles, kappa_det

__all__ = ["FIGURE_SIZES_PX", "DPI", "method_style", "workspace_figure", "efforts_figure", "zeta_figure",
           "rigidity_figure", "disturbance_figure", "heldout_figure"]

#: [px] (width, height) of every figure kind
FIGURE_SIZES_PX = {
    "workspace": (800, 800),
    "efforts": (1200, 700),
    "zeta": (1200, 650),
    "rigidity": (1100, 500),
    "disturbance": (1200, 550),
    "heldout": (1200, 500),
}
DPI = 100
_COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#7f7f7f"]
_FIXED_STYLES = {"truncated": 0, "ikr": 1, "ddp": 2, "ddp-effort": 3, "fixed": 8}
_OTHER_COLORS = ["#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22", "#393b79", "#ad494a", "#637939",
                 "#e7969c", "#7b4173"]
#: efforts beyond this multiple of the limit are clipped in the plot (a singular motion reaches 1e6 N)
_EFFORT_CLIP = 4.0


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def method_style(name: str, index: int = 0) -> dict:
    """Line style of a method: fixed colours for the planners and the reference, a palette for the others.

    The others (learned policies) take ``_OTHER_COLORS[index % 10]``, ``index`` being the method's position
    in the report's list, and are dash-dotted.
    """
    if name in _FIXED_STYLES:
        return {"color": _COLORS[_FIXED_STYLES[name]]}
    return {"color": _OTHER_COLORS[index % len(_OTHER_COLORS)], "linestyle": "-."}


def _figure(kind: str, nrows: int = 1, ncols: int = 1, **kwargs):
    plt = _pyplot()
    w, h = FIGURE_SIZES_PX[kind]
    fig, axes = plt.subplots(nrows, ncols, figsize=(w / DPI, h / DPI), dpi=DPI, layout="constrained",
                             squeeze=False, **kwargs)
    return fig, axes


def _save(fig, path) -> None:
    fig.savefig(path, dpi=DPI, metadata={"Software": None})
    _pyplot().close(fig)


def zeta0_det_grid(robot, alpha: float, half_width: float = 0.35, n: int = 211, center=(0.0, 0.0)):
    """``det(A_hat)`` of the plain 3RRR (zeta = 0) over an x, y grid at orientation ``alpha``.

    alpha : float [rad]; half_width : float [m], the grid spans +-half_width in x and y around ``center``.
    Returns ``x`` (n,), ``y`` (n,) [m] and ``det`` (n, n) [m^5] indexed ``[iy, ix]`` (NaN where a chain
    cannot close), plus ``kappa`` (n, n), kappa_inv (NaN where unreachable).
    """
    p = robot.params
    x = center[0] + np.linspace(-half_width, half_width, n)
    y = center[1] + np.linspace(-half_width, half_width, n)
    xx, yy = np.meshgrid(x, y)
    X = np.stack([xx, yy, np.full_like(xx, alpha)], axis=-1)
    ch = chain_angles(p, X, np.zeros(3))
    kappa, det = kappa_det(p, X, ch.beta)                   # det(A_hat) / l3^3, NaN where unreachable
    return x, y, np.where(ch.reachable, det * p.l3**3, np.nan), np.where(ch.reachable, kappa, np.nan)


def _draw_robot(ax, robot, X, zeta, color, label, linestyle="-", theta=None):
    """Chains A-B-C and the end-effector triangle at pose X (3,) with redundant joints zeta (3,).

    theta (3,) [rad]: the active angles when known (a simulated state); else from inverse kinematics.
    """
    p = robot.params
    if theta is None:
        theta, _ = kin.inverse_kinematics(p, X, zeta, on_unreachable="nan")
    if not np.all(np.isfinite(theta)):
        return
    A, B, C = kin.chain_points(p, X, zeta, theta)
    for i in range(3):
        pts = np.array([A[i], B[i], C[i]])
        ax.plot(pts[:, 0], pts[:, 1], color=color, lw=1.6, ls=linestyle, marker="o", ms=3,
                label=label if i == 0 else None)
    tri = np.vstack([C, C[:1]])
    ax.fill(tri[:, 0], tri[:, 1], color=color, alpha=0.35)
    ax.plot(tri[:, 0], tri[:, 1], color=color, lw=1.2)
    ax.plot(A[:, 0], A[:, 1], "s", color=color, ms=6)


def workspace_figure(path, robot, task, X_path, poses, *, title: str = "") -> None:
    """The workspace like the paper's Fig. 3a.

    Draws the guides (their 600 mm strokes on the 900 mm triangle), the plain 3RRR's reachable set and
    its type II singularity locus ``det(A_hat) = 0`` at zeta = 0 (a contour over x, y at the path's
    mid-time orientation), the end-effector path, and the robot at the given poses.

    path : output PNG; X_path : (N, 3) [m, m, rad] the task path;
    poses : list of ``(label, X (3,), zeta (3,))`` drawn solid in order (start first), or
    ``(label, X, zeta, theta (3,))`` for a simulated state, drawn dashed (like the paper's Fig. 3b).
    """
    p = robot.params
    fig, axes = _figure("workspace")
    ax = axes[0, 0]
    alpha_mid = float(X_path[len(X_path) // 2, 2])
    x, y, det, kappa = zeta0_det_grid(robot, alpha_mid)
    im = ax.pcolormesh(x, y, kappa, cmap="Greens", vmin=0.0, vmax=float(np.nanmax(kappa)), shading="auto",
                       alpha=0.6, rasterized=True)
    fig.colorbar(im, ax=ax, shrink=0.7, label=rf"$\kappa^{{-1}}$ of the 3RRR ($\zeta = 0$, $\alpha$ = "
                                             rf"{np.rad2deg(alpha_mid):.0f}°)")
    if np.nanmin(det) < 0 < np.nanmax(det):
        ax.contour(x, y, np.ma.masked_invalid(det), levels=[0.0], colors="black", linewidths=1.5,
                   linestyles="--")
        # a finer grid around the path: the locus has islands of a few mm that the coarse grid misses
        lo, hi = X_path[:, :2].min(axis=0), X_path[:, :2].max(axis=0)
        xf, yf, detf, _ = zeta0_det_grid(robot, alpha_mid, half_width=0.5 * float(np.max(hi - lo)) + 0.02, n=161,
                                         center=0.5 * (lo + hi))
        if np.nanmin(detf) < 0 < np.nanmax(detf):
            ax.contour(xf, yf, np.ma.masked_invalid(detf), levels=[0.0], colors="black", linewidths=1.0,
                       linestyles="--")
        ax.plot([], [], "k--", lw=1.5, label=rf"3RRR singularity locus, $\alpha$ = {np.rad2deg(alpha_mid):.0f}°")
    # where the path itself is singular for the 3RRR: a sign change of det(A_hat) along it at zeta = 0
    theta0, _ = kin.inverse_kinematics(p, X_path, np.zeros(3), on_unreachable="nan")
    d0 = np.full(len(X_path), np.nan)
    okp = np.all(np.isfinite(theta0), axis=-1)
    if np.any(okp):
        d0[okp] = robot.det_A_hat(X_path[okp], np.zeros(3))
    cross = np.where(np.sign(d0[1:]) * np.sign(d0[:-1]) < 0)[0]
    if cross.size:
        Xc = X_path[cross]
        ax.plot(Xc[:, 0], Xc[:, 1], "X", color="black", ms=11, zorder=7,
                label="3RRR singular on the path (" + ", ".join(
                    rf"$\alpha$ = {a:.0f}°" for a in np.unique(np.round(np.rad2deg(Xc[:, 2])))[:3]) + ")")
    # guides: the triangle tangent to the circle of radius a, and the strokes on it
    org, dirs = p.guide_origins, p.guide_directions
    half_side = p.a * np.sqrt(3.0)
    for i in range(3):
        ends = org[i] + np.array([-half_side, half_side])[:, None] * dirs[i]
        ax.plot(ends[:, 0], ends[:, 1], color="0.6", lw=1.0)
        stroke = org[i] + np.array([-p.zeta_max, p.zeta_max])[:, None] * dirs[i]
        ax.plot(stroke[:, 0], stroke[:, 1], color="0.25", lw=4.0, solid_capstyle="butt",
                label="guides (stroke)" if i == 0 else None)
    styles = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd"]
    for k, (label, X, zeta, *theta) in enumerate(poses):
        th = np.asarray(theta[0], float) if theta else None
        _draw_robot(ax, robot, np.asarray(X, float), np.asarray(zeta, float), styles[k % len(styles)], label,
                    linestyle="--" if theta else "-", theta=th)
    ax.plot(X_path[:, 0], X_path[:, 1], color="#ff7f0e", lw=2.5, label="end-effector path", zorder=5)
    ax.plot(X_path[[0, -1], 0], X_path[[0, -1], 1], "o", color="#ff7f0e", ms=5, zorder=6)
    lim = 0.58
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title or f"Workspace: {task.task_id}")
    ax.legend(loc="lower left", fontsize=8, framealpha=0.9)
    _save(fig, path)


def efforts_figure(path, motions, limits, *, title: str = "") -> None:
    """Actuator efforts over time against their limits (paper Fig. 4), one line per method.

    motions : list of ``(name, label, t (N,) [s], efforts (N, 6) Theta order [N m x3, N x3])``;
    limits : (6,) effort limits. Values beyond 4 x the limit are clipped (noted in the panel).
    """
    fig, axes = _figure("efforts", 2, 3, sharex=True)
    names = [r"$\tau_1$ [N m]", r"$\tau_2$ [N m]", r"$\tau_3$ [N m]", r"$F_1$ [N]", r"$F_2$ [N]", r"$F_3$ [N]"]
    for k in range(6):
        ax = axes[k // 3, k % 3]
        lim = float(limits[k])
        clipped = gaps = False
        peak = 0.0
        for j, (name, label, t, eff) in enumerate(motions):
            e = np.asarray(eff[:, k], float)
            cap = _EFFORT_CLIP * lim
            gaps |= bool(np.any(~np.isfinite(e)))
            clipped |= bool(np.any(np.abs(e[np.isfinite(e)]) > cap))
            e = np.where(np.isfinite(e), np.clip(e, -cap, cap), np.nan)       # unreachable samples: a gap
            peak = max(peak, float(np.nanmax(np.abs(e), initial=0.0)))
            ax.plot(t, e, lw=1.3, label=label, **method_style(name, j))
        for s in (-1, 1):
            ax.axhline(s * lim, color="k", ls="--", lw=1.0, label="limit" if (s == 1 and k == 0) else None)
        top = max(1.15 * lim, 1.05 * peak)
        ax.set_ylim(-top, top)
        ax.set_ylabel(names[k])
        notes = ([f"clipped at {_EFFORT_CLIP:g}x limit"] if clipped else []) + (
            ["gaps: pose unreachable or singular"] if gaps else [])
        if notes:
            ax.text(0.02, 0.96, "; ".join(notes), transform=ax.transAxes, fontsize=7, va="top", color="0.3")
        if k >= 3:
            ax.set_xlabel("t [s]")
        ax.grid(alpha=0.3)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=min(len(labels), 6 if len(labels) <= 6 else 3),
               fontsize=8)
    fig.suptitle(title or "Actuator efforts against their limits")
    _save(fig, path)


def zeta_figure(path, t, zeta, t_ref, zeta_ref, *, others=(), zeta_max=None, title: str = "") -> None:
    """zeta(t) of the global optimisation against its IKR reference (paper Fig. 5), one column per axis.

    Top row: zeta_i(t) [mm]; bottom row: the difference to the reference [mm] (the compromise the
    optimisation makes for lower accelerations), the reference interpolated onto ``t``.
    t (N,), t_ref (M,) [s]; zeta (N, 3), zeta_ref (M, 3) [m] or None;
    others : list of ``(name, label, t, zeta)`` drawn thin; zeta_max : [m] stroke limit lines.
    """
    fig, axes = _figure("zeta", 2, 3, sharex=True, height_ratios=[2, 1])
    zeta = np.asarray(zeta, float)
    for i in range(3):
        ax, dax = axes[0, i], axes[1, i]
        ax.plot(t, 1e3 * zeta[:, i], lw=2.6, label="global optimisation (ddp)", **method_style("ddp"))
        for j, (name, label, tt, zz) in enumerate(others):
            ax.plot(tt, 1e3 * np.asarray(zz)[:, i], lw=1.0, alpha=0.8, label=label, **method_style(name, j))
        if zeta_ref is not None:
            zr = np.asarray(zeta_ref, float)[:, i]
            ax.plot(t_ref, 1e3 * zr, "k--", lw=1.3, label="reference (high-gain IKR)", zorder=5)
            dax.plot(t, 1e3 * (zeta[:, i] - np.interp(t, t_ref, zr)), lw=1.5, label="ddp - reference",
                     **method_style("ddp"))
            for j, (name, label, tt, zz) in enumerate(others):
                dax.plot(tt, 1e3 * (np.asarray(zz)[:, i] - np.interp(tt, t_ref, zr)), lw=1.0, alpha=0.8,
                         **method_style(name, j))
        dax.axhline(0.0, color="k", lw=0.8)
        if zeta_max is not None:
            for s in (-1, 1):
                ax.axhline(s * 1e3 * zeta_max, color="0.5", ls=":", lw=1.0)
        dax.set_xlabel("t [s]")
        ax.set_ylabel(rf"$\zeta_{i + 1}$ [mm]")
        dax.set_ylabel("minus reference [mm]")
        ax.set_title(f"({'ABC'[i]}) " + rf"$\zeta_{i + 1}$")
        ax.grid(alpha=0.3)
        dax.grid(alpha=0.3)
    fig.legend(*axes[0, 0].get_legend_handles_labels(), loc="outside lower center", ncol=4, fontsize=8)
    fig.suptitle(title or "Reference and final zeta of the global optimisation")
    _save(fig, path)


def rigidity_figure(path, curves, *, title: str = "") -> None:
    """Rigidity index kappa_inv over time, one line per method; curves: ``(name, label, t, kappa)``."""
    fig, axes = _figure("rigidity")
    ax = axes[0, 0]
    for j, (name, label, t, kappa) in enumerate(curves):
        ax.plot(t, kappa, lw=1.5, label=label, **method_style(name, j))
    ax.set_ylim(0.0, 1.02)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(r"rigidity $\kappa^{-1} = \sigma_{min}/\sigma_{max}$ of $\hat{A}$ (0: unreachable)")
    ax.grid(alpha=0.3)
    fig.legend(*ax.get_legend_handles_labels(), loc="outside right upper", fontsize=8)
    ax.set_title(title or "Rigidity over time")
    _save(fig, path)


def disturbance_figure(path, curves, *, moment: float, missing=(), title: str = "") -> None:
    """End-effector error under the disturbance moment, position [mm] and orientation [deg], log scale.

    curves : list of ``(name, label, t (K,) [s], error_mm (K,), error_deg (K,), completed)``; a run that
    did not complete (it reached a singularity) ends with a cross; moment : [N m];
    missing : list of ``(label, reason)`` of methods without a curve (named in the panel).
    Errors below 1e-6 (mm or deg: round-off) are drawn at that floor.
    """
    fig, axes = _figure("disturbance", 1, 2, sharex=True)
    floor = 1e-6
    above = [False, False]
    for j, (name, label, t, e_mm, e_deg, completed) in enumerate(curves):
        t = np.asarray(t, float)
        if not completed and t.size:
            label = f"{label} (lost at t = {t[-1]:.3g} s)"
        for k, e in enumerate((e_mm, e_deg)):
            e = np.maximum(np.nan_to_num(np.asarray(e, float), nan=np.inf), floor)
            above[k] |= bool(np.any(e > floor))
            style = method_style(name, j)
            axes[0, k].semilogy(t, e, lw=1.4, label=label, **style)
            if not completed and t.size:
                axes[0, k].plot(t[-1:], e[-1:], "x", ms=10, mew=2.5, **style)
    for k, what in enumerate(("position error [mm]", "orientation error [deg]")):
        if curves and not above[k]:
            axes[0, k].text(0.5, 0.6, f"every error <= {floor:g} (round-off level)", ha="center",
                            transform=axes[0, k].transAxes, color="0.3")
        axes[0, k].set_xlabel("t [s]")
        axes[0, k].set_ylabel(what)
        axes[0, k].grid(alpha=0.3, which="both")
    if curves:
        fig.legend(*axes[0, 0].get_legend_handles_labels(), loc="outside lower center",
                   ncol=min(len(curves), 4 if len(curves) <= 8 else 3), fontsize=8)
    else:
        for k in range(2):
            axes[0, k].text(0.5, 0.5, "no disturbed simulation available", ha="center", transform=axes[0, k].transAxes)
    if missing:
        axes[0, 1].text(0.02, 0.02, "not simulated: " + "; ".join(f"{lab} ({why})" for lab, why in missing),
                        transform=axes[0, 1].transAxes, fontsize=8, va="bottom", color="0.3", wrap=True)
    fig.suptitle(title or f"End-effector error under a {moment:+.1f} N m disturbance on alpha")
    _save(fig, path)


def heldout_figure(path, methods, values, *, title: str = "") -> None:
    """Distributions over the held-out suite: peak effort ratio, min rigidity, final disturbed error.

    methods : list of ``(name, label)`` (the boxes are named by ``name``, without a ``policy:`` prefix);
    values : dict name -> dict with arrays ``peak_effort_ratio``,
    ``min_rigidity``, ``disturbed_final_error_mm`` (one entry per task; NaN or inf allowed).
    """
    fig, axes = _figure("heldout", 1, 3)
    keys = [("peak_effort_ratio", "peak effort / limit", True), ("min_rigidity", r"min $\kappa^{-1}$", False),
            ("disturbed_final_error_mm", "final error under disturbance [mm]", True)]
    for k, (key, label, log) in enumerate(keys):
        ax = axes[0, k]
        data, labels, colors, lost = [], [], [], []
        for j, (name, mlabel) in enumerate(methods):
            v = np.asarray(values[name][key], float)
            lost.append(int(np.sum(np.isinf(v))))
            v = v[np.isfinite(v)]
            if log:
                v = np.maximum(v, 1e-4)
            data.append(v if v.size else np.array([np.nan]))
            labels.append(name.removeprefix("policy:"))
            colors.append(method_style(name, j)["color"])
        bp = ax.boxplot(data, tick_labels=labels, patch_artist=True, widths=0.6)
        for patch, c in zip(bp["boxes"], colors):
            patch.set_facecolor(c)
            patch.set_alpha(0.5)
        if log:
            ax.set_yscale("log")
        if key == "peak_effort_ratio":
            ax.axhline(1.0, color="k", ls="--", lw=1.0)
        for j, n_inf in enumerate(lost):
            if n_inf:
                ax.text(j + 1, 1.0, f"inf\n{n_inf}", transform=ax.get_xaxis_transform(), ha="center", va="bottom",
                        fontsize=6, color="0.25")
        ax.set_ylabel(label)
        ax.tick_params(axis="x", labelrotation=45, labelsize=8)
        for lab in ax.get_xticklabels():
            lab.set_horizontalalignment("right")
            lab.set_rotation_mode("anchor")
        ax.grid(alpha=0.3, axis="y")
    fig.suptitle(title or "Held-out random tasks")
    _save(fig, path)
