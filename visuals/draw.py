"""Drawing the robot's frames for :mod:`.animate`: one headless matplotlib Figure on an Agg canvas,
its moving artists created once and moved for every frame. The still parts (axes, ticks, legend)
are drawn once and restored for every frame, and only the moving artists drawn over them (blitting):
text is what costs most to draw.

The picture: the robot in the left panel (x, y in m, equal scales, fixed limits over the run:
every point of the robot within the reach of its chain from the centre of mass), the legend and
the readouts (time, q_b, sigma_1, sigma_2) in the right-hand column, where they never hide the
robot. A frame in which part of the robot is outside those limits (a run that diverged) says so
there, in red, instead of silently losing the robot.
"""

from __future__ import annotations

import math

import numpy as np

#: the base spring: coils of the zigzag, its half-width (fraction of l_0), straight ends (fraction)
COILS, SPRING_WIDTH, SPRING_LEAD = 6, 0.05, 0.15
#: rotor tick length, fraction of the shorter link
TICK = 0.22
_LINKS = ("tab:blue", "tab:orange")
_ROTOR, _PATH, _SPRING, _GOAL = "tab:red", "tab:green", "tab:brown", "0.55"
_STYLE = {"font.size": 8, "axes.titlesize": 9, "legend.fontsize": 7.5, "axes.grid": True,
          "grid.alpha": 0.35}


def spring_points(a: np.ndarray, b: np.ndarray, width: float, coils: int = COILS) -> np.ndarray:
    """A zigzag from a to b (m, 2): straight ends, then 2 coils points either side of the axis
    at +-width."""
    d = b - a
    u = d / max(np.hypot(*d), 1e-12)
    n = np.array([-u[1], u[0]])
    f = np.linspace(SPRING_LEAD, 1 - SPRING_LEAD, 2 * coils + 1)
    side = np.where(np.arange(f.size) % 2 == 1, width, 0.0) * np.where(np.arange(f.size) % 4 == 1, 1, -1)
    zig = a + np.outer(f, d) + np.outer(side, n)
    return np.vstack([a, zig, b])


def _limits(shapes, goals, reach: float):
    """(x0, x1, y0, y1) holding every finite drawn point within +-reach of the centre of mass."""
    pts = [np.vstack([s.base_outline, *s.links, s.tip[None]]) for s in shapes + (goals or [])]
    pts = np.vstack(pts)
    pts = pts[np.all(np.isfinite(pts) & (np.abs(pts) <= reach), axis=1)]
    if pts.size == 0:
        return -reach, reach, -reach, reach
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.06 * max(hi - lo) + 0.05
    return lo[0] - pad, hi[0] + pad, lo[1] - pad, hi[1] + pad


def _equal(limits, ratio: float):
    """The limits widened about their centre so that x range / y range = ratio (the axes box's
    width / height): equal scales on both axes, filling the box."""
    x0, x1, y0, y1 = limits
    w, h = x1 - x0, y1 - y0
    w, h = max(w, h * ratio), max(h, w / ratio)
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    return cx - w / 2, cx + w / 2, cy - h / 2, cy + h / 2


def _artists(ax, goals_shown: bool):
    """Every moving artist, created once (empty), with the legend's labels."""
    from matplotlib.patches import Polygon

    a = {}
    if goals_shown:
        kw = dict(color=_GOAL, lw=1.0, ls="--", alpha=0.8, zorder=1)
        a["goal"], = ax.plot([], [], label="target: rigid at $q_d$", **kw)
        a["goal_base"], = ax.plot([], [], **kw)
        a["goal_tip"], = ax.plot([], [], "x", color=_GOAL, ms=7, mew=1.5, zorder=1)
    a["base"] = ax.add_patch(Polygon(np.zeros((4, 2)), closed=True, fc="0.88", ec="0.3", lw=1.0,
                                     zorder=2, label="base B₀"))
    a["spring"], = ax.plot([], [], color=_SPRING, lw=1.2, zorder=3, label="base spring $l_0 + q_b$")
    a["chords"], = ax.plot([], [], color="0.35", lw=0.6, ls=":", zorder=3, label="chords (undeformed)")
    a["path"], = ax.plot([], [], color=_PATH, lw=1.0, alpha=0.8, zorder=3, label="end-effector path")
    a["links"] = [ax.plot([], [], color=c, lw=2.6, solid_capstyle="round", zorder=4,
                          label=f"link B{'₁₂'[i]}")[0] for i, c in enumerate(_LINKS)]
    a["rotors"], = ax.plot([], [], color=_ROTOR, lw=1.6, zorder=6, label="rotor angle $q_m$")
    a["joints"], = ax.plot([], [], "o", ms=6, mfc="white", mec="k", mew=1.2, zorder=5, label="joints O₁, O₂")
    a["tip"], = ax.plot([], [], "o", ms=5, color=_PATH, mec="k", mew=0.6, zorder=6, label="end effector")
    a["centre"], = ax.plot([0.0], [0.0], "+", color="k", ms=8, mew=1.0, zorder=2, label="centre of mass")
    return a


def _figure(size, limits, goals_shown: bool, k: float, k_sigma: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    dpi = 100
    fig = Figure(figsize=(size[0] / dpi, size[1] / dpi), dpi=dpi)
    canvas = FigureCanvasAgg(fig)
    box = (0.085, 0.1, 0.6, 0.8)
    ax = fig.add_axes(box)
    x0, x1, y0, y1 = _equal(limits, box[2] * size[0] / (box[3] * size[1]))
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    art = _artists(ax, goals_shown)
    handles = [art["base"], art["spring"], *art["links"], art["chords"], art["joints"], art["rotors"],
               art["tip"], art["path"], *([art["goal"]] if goals_shown else []), art["centre"]]
    fig.legend(handles=handles, loc="upper left", bbox_to_anchor=(0.7, 0.9), frameon=False,
               borderaxespad=0.0, handlelength=1.8, labelspacing=0.55)
    fig.text(0.7, 0.1, f"drawn magnified:\n  link deflection ×{k:g}\n  joint deformation σ ×{k_sigma:g}",
             va="bottom", ha="left", fontsize=7.5, color="0.25")
    art["title"] = fig.text(0.385, 0.955, "", ha="center", va="center", fontsize=10)
    art["readout"] = fig.text(0.7, 0.23, "", va="bottom", ha="left", fontsize=8, family="monospace")
    art["outside"] = fig.text(0.7, 0.02, "", va="bottom", ha="left", fontsize=8, color="tab:red")
    art["limits"] = (x0, x1, y0, y1)
    return fig, canvas, art


def _inside(shape, limits) -> bool:
    """Whether every point of the robot is within the frame's limits (and finite)."""
    x0, x1, y0, y1 = limits
    pts = np.vstack([shape.base_outline, *shape.links, shape.tip[None]])
    return bool(np.all(np.isfinite(pts)) and np.all((pts[:, 0] >= x0) & (pts[:, 0] <= x1)
                                                    & (pts[:, 1] >= y0) & (pts[:, 1] <= y1)))


def _decimals(times) -> int:
    """Decimals of the time readout: the frame interval's own where it has at most 6 (0.05 s:
    2, 0.025 s: 3), else enough to tell consecutive frames apart; at least 2."""
    dt = float(times[1] - times[0]) if len(times) > 1 else 1.0
    for d in range(2, 7):
        if abs(round(dt, d) - dt) <= 1e-9 * dt:
            return d
    return max(2, math.ceil(-math.log10(dt / 2)))


def _update(art, shape, goal, path_xy, spring_width: float, tick: float) -> None:
    """Move the artists to one frame's shapes (tick: the rotor ticks' length, m)."""
    art["base"].set_xy(shape.base_outline[:4])
    art["spring"].set_data(*spring_points(shape.base, shape.joints[0], spring_width).T)
    chord = np.vstack([shape.joints, shape.tip[None]])
    art["chords"].set_data(*chord.T)
    for line, pts in zip(art["links"], shape.links):
        line.set_data(*pts.T)
    art["joints"].set_data(*shape.joints.T)
    art["tip"].set_data([shape.tip[0]], [shape.tip[1]])
    art["path"].set_data(*path_xy.T)
    rot = np.full((6, 2), np.nan)  # two ticks, NaN-separated
    rot[0], rot[1] = shape.joints[0], shape.joints[0] + tick * shape.rotors[0]
    rot[3], rot[4] = shape.joints[1], shape.joints[1] + tick * shape.rotors[1]
    art["rotors"].set_data(*rot.T)
    if goal is not None:
        art["goal"].set_data(*np.vstack([goal.base, goal.joints, goal.tip[None]]).T)
        art["goal_base"].set_data(*goal.base_outline.T)
        art["goal_tip"].set_data([goal.tip[0]], [goal.tip[1]])


def render_frames(shapes, goals, times, states, params, k: float, k_sigma: float, title: str,
                  size=(640, 480)):
    """Yield one RGB frame (size[1], size[0], 3) uint8 per shape: shapes and goals (or None) as
    from :func:`.animate.robot_shape`, times (s) and states (m, 10) for the readouts."""
    from matplotlib import rc_context

    # no point of the robot is farther from the centre of mass than the chain from a base corner
    # to the tip is long (q_b allowed 25 % of it): points beyond have diverged and are not framed
    corner = math.sqrt(3.0 * params.J_0 / params.m_0)  # half the diagonal of the base square
    reach = 1.25 * (corner + params.l_0 + params.l_1 + params.l_2)
    tips = np.array([s.tip for s in shapes])
    d = _decimals(times)
    title = str(title or "").replace("$", r"\$")
    with rc_context(_STYLE):
        fig, canvas, art = _figure(size, _limits(shapes, goals, reach), goals is not None, k, k_sigma)
        tick = TICK * min(params.l_1, params.l_2)
        limits = art.pop("limits")
        moving = [a for key, v in art.items() for a in (v if isinstance(v, list) else [v])]
        moving.sort(key=lambda a: a.get_zorder())  # stable: creation order within a layer
        for a in moving:
            a.set_animated(True)
        canvas.draw()
        still = canvas.copy_from_bbox(fig.bbox)
        for j, shape in enumerate(shapes):
            _update(art, shape, None if goals is None else goals[j], tips[: j + 1],
                    SPRING_WIDTH * params.l_0, tick)
            x = states[j]
            art["title"].set_text(f"{title}: t = {times[j]:.{d}f} s" if title else f"t = {times[j]:.{d}f} s")
            art["readout"].set_text(f"q_b = {x[0]:+.4g} m\nσ₁  = {x[8] - x[2]:+.4g} rad\n"
                                    f"σ₂  = {x[9] - x[3]:+.4g} rad")
            art["outside"].set_text("" if _inside(shape, limits) else
                                    "part of the robot is outside the\nframe: the run diverged")
            canvas.restore_region(still)
            for a in moving:
                fig.draw_artist(a)
            yield np.asarray(canvas.buffer_rgba())[:, :, :3].copy()
