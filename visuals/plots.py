"""Figures of a run's results in the style of the paper's figures 2-5 and 7 (section 4).

``plot_results(times, columns, out_dir)`` writes PNG files, one per figure, for the signals
present in ``columns`` ("<instance>.<variable>" -> (n,) array). Signals are found by the variable
name after the first dot, whatever the instance is called; a figure whose signals are all absent
is skipped. Rendering is headless: each figure is a ``matplotlib.figure.Figure`` drawn on its own
Agg canvas, so neither pyplot nor the process-wide backend is touched. Non-finite values (a
diverged run) are left out of the lines, which therefore end where the run stopped being finite.
Long runs are decimated for drawing by keeping each bucket's minimum and maximum, so peaks
(torque chattering, divergence) survive. A signal recorded with its envelope (the minimum,
maximum and mean over each output interval of its values at every step: ``[output] envelope``)
is drawn as that band with the mean on top, so a signal that changes sign at every step (the
motor torques of the paper scenario, and the energy they pump) reads as what it does instead of
an aliased band of samples. Small or large values are drawn scaled, the power of ten in the unit
of the axis label ("δ₁₂ (10⁻⁴ m)"), and the tracking error on a log axis.

matplotlib is imported when the function is called, so the rest of ``flexrobot.cosim`` does not
need it.
"""

from __future__ import annotations

import math
import pathlib
from typing import Mapping

import numpy as np

__all__ = ["plot_results"]

DPI = 120
#: at most this many points per drawn line (min/max decimation above it)
MAX_POINTS = 2000
#: |values| above this are treated as diverged (not drawn): keeps the axis scaling sane
HUGE = 1e30
#: floor of |e| for the error figure's log axis (|e| = 0 is drawn at this value)
LOG_FLOOR = 1e-16
#: an axis whose largest |value| is below SMALL or at least LARGE is drawn scaled by a power of ten
SMALL, LARGE = 1e-2, 1e4
#: zlib level of the PNGs: the default 6 makes ~10 % smaller files for twice the encoding time
COMPRESS = 3

# fixed layout in inches (tight_layout costs more than drawing): figure width, panel height,
# gap between panels (room for a panel's subtitle), top (title), bottom (x label), left, right
_WIDTH, _PANEL, _GAP, _TOP, _BOTTOM, _LEFT, _RIGHT = 7.0, 1.55, 0.38, 0.55, 0.5, 0.85, 0.3
#: label offsets from the axes (inches): y label left of the tick labels, x label below them
_YLABEL, _XLABEL = 0.58, 0.27

_AXIS = {0: "base attitude", 1: "joint 1", 2: "joint 2"}

_SUB = str.maketrans("0123456789", "₀₁₂₃₄₅₆₇₈₉")
_BLUE = dict(color="tab:blue", lw=0.9)


def _sub(text) -> str:
    return str(text).translate(_SUB)


# Every figure: (file name, heading, panels); panel: (y label, [(variable, legend label, line
# style)], index into bounds["tau_oj"] of the +-bound to draw or None, panel subtitle). Labels
# are Unicode, mathtext only where a letter subscript has no Unicode glyph: every distinct
# mathtext string costs a few ms to parse in each process.
_FIGURES = (
    ("tracking.png", "Trajectory tracking of base attitude and joint angles",
     [(f"q{_sub(i)} (rad)", [(f"q_{i}", f"actual q{_sub(i)}", dict(color="tab:blue", lw=1.5)),
                            (f"qd_{i}", f"desired $q_{{d,{i}}}$", dict(color="k", lw=1.1, ls=":")),
                            (f"qh_{i}", f"hybrid $q_{{h,{i}}}$", dict(color="tab:orange", lw=1.0, ls="--"))],
       None, _AXIS[i]) for i in range(3)]),
    ("error_log10.png", "Tracking error convergence (log scale)",
     [(f"|e{_sub(i)}| (rad)", [(f"_abs_e_{i}", rf"$|q_{{d,{i}}} - q_{i}|$", _BLUE)], None, _AXIS[i])
      for i in range(3)]),
    ("base_joint_deformation.png", "Flexible vibration of the base and the joints",
     [("$q_b$ (m)", [("q_b", "base deformation $q_b$", _BLUE)], None, "base"),
      ("σ₁ (rad)", [("sigma_1", "joint 1 deformation σ₁", _BLUE)], None, "joint 1"),
      ("σ₂ (rad)", [("sigma_2", "joint 2 deformation σ₂", _BLUE)], None, "joint 2")]),
    ("modal_coordinates.png", "Modal coordinates of the flexible links",
     [(f"δ{_sub(i)}{_sub(j)} (m)", [(f"delta_{i}{j}", f"δ{_sub(i)}{_sub(j)}", _BLUE)], None,
       f"link B{_sub(i)}, mode {j}") for i in (1, 2) for j in (1, 2)]),
    ("torques.png", "Driving torques",
     [("τ₀ (N·m)", [("tau_0", "τ₀ (slow, base)", _BLUE)], 0, "base attitude"),
      ("τₙₛ₁ (N·m)", [("tau_ns1", "τₙₛ₁ (slow, joint 1)", _BLUE)], 1, "joint 1"),
      ("τₙₛ₂ (N·m)", [("tau_ns2", "τₙₛ₂ (slow, joint 2)", _BLUE)], 2, "joint 2"),
      ("τₘ₁ (N·m)", [("tau_m1", "motor τₘ₁", _BLUE),
                    ("tau_nf1", r"fast $\tau_{nf1}$", dict(color="tab:red", lw=0.6, alpha=0.8))],
       None, "motor 1, compensated"),
      ("τₘ₂ (N·m)", [("tau_m2", "motor τₘ₂", _BLUE),
                    ("tau_nf2", r"fast $\tau_{nf2}$", dict(color="tab:red", lw=0.6, alpha=0.8))],
       None, "motor 2, compensated")]),
    ("energy.png", "Total mechanical energy",
     [("E (J)", [("E_total", "total energy E", dict(color="tab:blue", lw=1.2))], None, "")]),
)


#: the figures drawn on a log y axis
_LOG = frozenset({"error_log10.png"})
#: the variables any figure draws (the |error| ones are derived from q_i and qd_i)
_USED = frozenset(v for _, _, panels in _FIGURES for _, lines, _, _ in panels for v, _, _ in lines)

STYLE = {"font.size": 9, "axes.titlesize": 9, "legend.fontsize": 8, "axes.grid": True,
          "grid.alpha": 0.4, "grid.linestyle": "-", "lines.antialiased": True, "path.simplify": True,
          "agg.path.chunksize": 10000}


def plot_results(times, columns: dict[str, np.ndarray], out_dir, bounds: dict | None = None,
                 title: str = "", envelope: dict | None = None) -> list[pathlib.Path]:
    """Write the result figures present in ``columns`` to ``out_dir``; return the files written.

    times: (n,) seconds. columns: "<instance>.<variable>" -> (n,) array; the variable is what
    follows the first dot (a key without a dot is taken whole), the first instance wins when two
    have the same variable. bounds: optional {"tau_oj": [b0, b1, b2]} (N.m, eq. 49 k0+k1+k2+gamma),
    drawn as dashed +-lines on the tau_0 and tau_ns plots. title: prefixed to every figure's title.
    envelope: optional "<instance>.<variable>" -> (minimum, maximum, mean) arrays over each
    output interval, at ``times``: such a variable is drawn as its band and its mean.

    Files, in this order, each only if one of its signals is present: tracking.png (fig. 2),
    error_log10.png (fig. 3), base_joint_deformation.png (fig. 4), modal_coordinates.png
    (fig. 5), torques.png (fig. 7), energy.png. When the run ends non-finite (diverged), every
    panel marks the time from which it was and the figure title says so.
    """
    from matplotlib import rc_context
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    out_dir = pathlib.Path(out_dir)
    t, sig, t_bad = _prepare(times, columns)
    if t.size == 0:
        return []
    bands = _bands(envelope, t.size, sig)
    tau_bounds = _bounds(bounds)
    for i in range(3):  # fig. 3: |qd_i - q_i|, |e| = 0 drawn at the floor, NaN stays NaN
        if f"q_{i}" in sig and f"qd_{i}" in sig:
            with np.errstate(invalid="ignore"):
                sig[f"_abs_e_{i}"] = np.maximum(np.abs(sig[f"qd_{i}"] - sig[f"q_{i}"]), LOG_FLOOR)
    title = str(title or "").replace("$", r"\$")  # a literal title, never mathtext
    written: list[pathlib.Path] = []
    with rc_context(STYLE):
        for name, heading, panels in _FIGURES:
            panels = [p for p in panels if any(v in sig for v, _, _ in p[1])]
            if not panels:
                continue
            n = len(panels)
            top = _TOP + (0.18 if t_bad is not None else 0.0)  # a second title line
            fig = Figure(figsize=(_WIDTH, top + _BOTTOM + n * _PANEL + (n - 1) * _GAP), dpi=DPI)
            FigureCanvasAgg(fig)
            axes = fig.subplots(n, 1, sharex=True, squeeze=False, gridspec_kw=_margins(fig, n, top))[:, 0]
            for ax, (ylabel, lines, bound_i, sub) in zip(axes, panels):
                log = name in _LOG
                scale = 1.0 if log else _scale([sig[v] for v, _, _ in lines if v in sig]
                                               + [y for v, _, _ in lines if v in bands for y in bands[v][:2]])
                for var, label, kw in lines:
                    if var in bands:
                        _band(ax, t, bands[var], scale, label, kw)
                    elif var in sig:
                        tt, yy = _decimate(t, sig[var])
                        ax.plot(tt, yy / scale, label=label, **kw)
                if bound_i is not None and tau_bounds is not None and bound_i < len(tau_bounds):
                    b = tau_bounds[bound_i]
                    if math.isfinite(b) and b > 0:
                        ax.axhline(b / scale, color="tab:gray", ls="--", lw=0.9, label=f"eq. 49 bound ±{b:g} N·m")
                        ax.axhline(-b / scale, color="tab:gray", ls="--", lw=0.9)
                if t_bad is not None:
                    ax.axvline(t_bad, color="tab:red", ls=":", lw=1.0)
                if log:
                    ax.set_yscale("log")
                _finish(ax, _scaled_label(ylabel, scale), sub, log)
            axes[-1].set_xlabel("t (s)")
            axes[-1].xaxis.set_label_coords(0.5, -_XLABEL / _PANEL)
            axes[-1].xaxis.set_major_locator(_locator(8))  # shared by the panels
            axes[-1].set_xlim(float(t[0]), float(t[-1]) if t[-1] > t[0] else float(t[0]) + 1.0)
            heading = f"{title}: {heading}" if title else heading
            if t_bad is not None:
                heading += f"\n(diverged: non-finite values from t = {t_bad:.6g} s, red dotted line)"
            fig.suptitle(heading, fontsize=10, y=1 - 0.08 / fig.get_figheight(), va="top")
            out_dir.mkdir(parents=True, exist_ok=True)
            path = out_dir / name
            fig.savefig(path, dpi=DPI, format="png", pil_kwargs={"compress_level": COMPRESS})
            written.append(path)
    return written


def _prepare(times, columns: Mapping[str, np.ndarray]):
    """(t, {variable: float array with NaN where not finite}, t_bad) for the finite times.

    t_bad: the earliest time from which a drawn signal stays non-finite to the end of the run
    (it diverged), or None.
    """
    t = np.asarray(times, dtype=float).ravel()
    n = t.size
    keep = np.isfinite(t)
    everywhere = bool(keep.all())
    t = t[keep]
    sig: dict[str, np.ndarray] = {}
    t_bad = None
    for key, values in (columns or {}).items():
        var = str(key).split(".", 1)[1] if "." in str(key) else str(key)
        if var not in _USED or var in sig:
            continue
        try:
            y = np.array(values, dtype=float).ravel()  # a copy, safe to overwrite
        except (TypeError, ValueError):
            continue
        if y.size < n:  # a short column: NaN (not drawn) where it has no values
            y = np.concatenate([y, np.full(n - y.size, np.nan)])
        y = y[:n] if everywhere else y[:n][keep]
        with np.errstate(invalid="ignore"):
            bad = ~(np.abs(y) <= HUGE)  # NaN, +-inf and diverged values
        if bad.all():
            continue
        y[bad] = np.nan
        sig[var] = y
        if bad[-1]:
            first = int(np.flatnonzero(~bad)[-1]) + 1  # first of the non-finite tail
            t_bad = float(t[first]) if t_bad is None else min(t_bad, float(t[first]))
    return t, sig, t_bad


def _bands(envelope, n: int, sig: dict) -> dict:
    """variable -> (minimum, maximum, mean) float arrays of the drawn variables that have an
    envelope (the first instance of a name, as for the lines), NaN where not finite."""
    out = {}
    for key, parts in (envelope or {}).items():
        var = str(key).split(".", 1)[1] if "." in str(key) else str(key)
        if var not in _USED or var in out:
            continue
        arrays = []
        for values in parts:
            y = np.array(values, dtype=float).ravel()[:n]
            y = np.concatenate([y, np.full(n - y.size, np.nan)]) if y.size < n else y
            with np.errstate(invalid="ignore"):
                y[~(np.abs(y) <= HUGE)] = np.nan
            arrays.append(y)
        if len(arrays) == 3 and not np.isnan(arrays[2]).all():
            out[var] = tuple(arrays)
            sig.setdefault(var, arrays[2])
    return out


def _band(ax, t, band, scale: float, label: str, kw: dict) -> None:
    """A signal's envelope as a shaded band (each interval's minimum to maximum) under its mean."""
    lo, hi, mean = (y / scale for y in band)
    tb, lo, hi = _decimate_band(t, lo, hi)
    color = kw.get("color", "tab:blue")
    interval = f"{(t[1] - t[0]) * 1e3:.3g} ms" if t.size > 1 else "interval"
    ax.fill_between(tb, lo, hi, color=color, alpha=0.25, lw=0, label=f"min-max per {interval}")
    ax.plot(*_decimate(t, mean), label=f"{label}, mean", **{**kw, "lw": min(kw.get("lw", 1.0), 1.0)})


def _decimate_band(t, lo, hi, max_points: int = MAX_POINTS):
    """(t, lo, hi) with at most ~max_points points: each bucket's lowest minimum, highest maximum."""
    k = int(math.ceil(t.size / max_points))
    if k <= 1:
        return t, lo, hi
    m = t.size // k
    return (t[:m * k:k], np.fmin.reduce(lo[:m * k].reshape(m, k), axis=1),
            np.fmax.reduce(hi[:m * k].reshape(m, k), axis=1))


def _scale(series) -> float:
    """10^k when the largest finite |value| of the series is below SMALL or at least LARGE (k the
    power of ten of it, rounded down), else 1."""
    peaks = [np.nanmax(np.abs(y)) for y in series if y.size and not np.isnan(y).all()]
    peak = max(peaks, default=0.0)
    if not math.isfinite(peak) or peak == 0.0 or SMALL <= peak < LARGE:
        return 1.0
    return 10.0 ** math.floor(math.log10(peak))


_SUPER = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def _scaled_label(label: str, scale: float) -> str:
    """'δ₁₂ (m)' as 'δ₁₂ (10⁻⁴ m)' when drawn divided by scale = 1e-4."""
    if scale == 1.0:
        return label
    power = "10" + str(round(math.log10(scale))).translate(_SUPER)
    head, sep, unit = label.rpartition(" (")
    return f"{head} ({power} {unit}" if sep else f"{label} ({power})"


def _bounds(bounds):
    if not isinstance(bounds, Mapping) or bounds.get("tau_oj") is None:
        return None
    try:
        return [float(b) if b is not None else math.nan for b in np.ravel(bounds["tau_oj"])]
    except (TypeError, ValueError):
        return None


def _decimate(t: np.ndarray, y: np.ndarray, max_points: int = MAX_POINTS):
    """(t, y) with at most ~max_points points: each bucket's min and max in time order."""
    n = t.size
    if n <= max_points:
        return t, y
    k = int(math.ceil(n / (max_points // 2)))
    m = n // k
    yb = y[:m * k].reshape(m, k)
    nan = np.isnan(yb)
    lo = np.where(nan, np.inf, yb).argmin(axis=1)
    hi = np.where(nan, -np.inf, yb).argmax(axis=1)
    base = np.arange(m) * k
    idx = np.stack([np.minimum(lo, hi), np.maximum(lo, hi)], axis=1) + base[:, None]
    idx = np.concatenate([idx.ravel(), np.arange(m * k, n)])
    # an all-NaN bucket gives a NaN point (argmin of all +inf is its first entry), so the line
    # keeps its gap where the run was not finite
    return t[idx], y[idx]


def _locator(nbins: int):
    from matplotlib.ticker import MaxNLocator

    return MaxNLocator(nbins=nbins, steps=[1, 2, 2.5, 5, 10])  # fewer ticks than the default: ~1 ms each


def _margins(fig, n: int, top: float) -> dict:
    w, h = fig.get_size_inches()
    return dict(left=_LEFT / w, right=1 - _RIGHT / w, top=1 - top / h, bottom=_BOTTOM / h,
                hspace=_GAP / _PANEL if n > 1 else 0.0)


def _finish(ax, ylabel: str, sub: str, log: bool = False):
    ax.set_ylabel(ylabel)
    # fixed label positions, aligned across panels (automatic ones cost a tick-box search per draw)
    ax.yaxis.set_label_coords(-_YLABEL / (_WIDTH - _LEFT - _RIGHT), 0.5)
    if not log:
        ax.yaxis.set_major_locator(_locator(5))
        # the values are scaled (the power of ten is in the label): plain tick labels, no offset
        # or "×10⁻⁴" text above the axis, where it ran into the panel's subtitle
        ax.ticklabel_format(axis="y", style="plain", useOffset=False)
    if sub:
        ax.set_title(sub, loc="left", fontsize=8, color="0.3", y=1.0, pad=3)  # y: no auto-positioning (slow)
    ax.grid(True, alpha=0.4)
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        # in the strip above the panel, right of the subtitle: never hides the curves
        ax.legend(handles, labels, loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=len(handles),
                  frameon=False, borderaxespad=0.1, handlelength=2.2, columnspacing=1.2)
