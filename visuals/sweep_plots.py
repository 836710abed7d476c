"""Figures of a sweep's table (runs.csv), next to it, in the style of :mod:`.plots`.

``plot_sweep(table, keys, out_dir, design=..., classify=...)`` writes, by the shape of the sweep:

* a grid over one parameter: ``metrics.png``, the metrics (final error, RMS error over the
  second half, peak motor torque, RMS joint deformation; per axis or joint) against the
  parameter, each point coloured by the run's outcome;
* a grid over two: ``heatmap.png``, the classification metric of the runs that completed (by
  default the final error, largest axis, on a log colour scale with its unit) and the outcome
  (converged / limit cycle / diverged / failed) over the two parameters;
* a random design (or a grid over more): ``ecdf.png``, the empirical distribution functions of
  the metrics, and ``scatter.png``, the classification metric against each parameter.

Headless as :mod:`.plots`: each figure is a ``matplotlib.figure.Figure`` on its own Agg canvas;
matplotlib is imported when the function is called.
"""

from __future__ import annotations

import math
import pathlib

import numpy as np

from .plots import COMPRESS, DPI, STYLE

#: the matplotlib modules the functions here import when called (a caller may load them ahead)
MATPLOTLIB_MODULES = ("matplotlib.figure", "matplotlib.backends.backend_agg", "matplotlib.colors",
                      "matplotlib.patches", "matplotlib.lines")

__all__ = ["plot_sweep"]

#: (column prefix, axis label) of the per-axis metrics drawn, on log scales
FAMILIES = (("final_error", "final |e| (rad)"), ("rms_error_second_half", "RMS e, second half (rad)"),
            ("peak_tau_m", "peak |τₘ| (N·m)"), ("rms_deformation_sigma", "RMS joint deformation σ (rad)"))
OUTCOME_COLORS = {"converged": "tab:green", "limit_cycle": "tab:orange", "diverged": "tab:red",
                  "failed": "tab:gray"}
_AXIS = ("base", "joint 1", "joint 2")
_MARKERS = "os^"
#: per-axis metrics whose index 0 is joint 1 (tau_m1, tau_m2)
_JOINTS_ONLY = ("peak_tau_m",)
_PANEL_W, _PANEL_H = 3.3, 2.6
#: drawn in place of 0 (or less) on a log axis
_FLOOR = 1e-16


def plot_sweep(table, keys: list[str], out_dir, *, design: str = "grid", title: str = "",
               classify: dict | None = None) -> list[pathlib.Path]:
    """Write the sweep's figures to ``out_dir``; return the files written. table: runs.csv as a
    DataFrame; keys: the parameter columns as written; classify: the [classify] table
    (``metric``, ``converged_below``, ``diverged_above``), drawn as threshold lines, and the
    metric's ``unit``."""
    from matplotlib import rc_context

    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    classify = classify or {"metric": "final_error", "converged_below": 1e-2, "diverged_above": 3.0}
    with rc_context(STYLE):
        if design == "grid" and len(keys) == 1:
            return [_metrics_figure(table, keys[0], out_dir / "metrics.png", title, classify)]
        if design == "grid" and len(keys) == 2:
            return [_heatmaps(table, keys, out_dir / "heatmap.png", title, classify)]
        return [_ecdf_figure(table, out_dir / "ecdf.png", title),
                _scatter_figure(table, keys, out_dir / "scatter.png", title, classify)]


def _with_unit(metric: str, classify: dict) -> str:
    unit = classify.get("unit", "")
    return f"{metric} ({unit.replace('.', '·')})" if unit else metric


def _figure(n: int, title: str, width: float = _PANEL_W, ncols: int | None = None):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    ncols = ncols or n
    nrows = math.ceil(n / ncols)
    fig = Figure(figsize=(width * ncols + 0.4, _PANEL_H * nrows + 0.6), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    for ax in axes[n:]:
        ax.set_visible(False)
    fig.suptitle(str(title).replace("$", r"\$"), fontsize=10)
    return fig, axes[:n]


def _save(fig, path: pathlib.Path) -> pathlib.Path:
    fig.savefig(path, dpi=DPI, format="png", pil_kwargs={"compress_level": COMPRESS})
    return path


def _columns(table, prefix: str) -> list[str]:
    return [c for c in table.columns if c.startswith(prefix + "_") and c[len(prefix) + 1:].isdigit()]


def _axis(prefix: str, col: str) -> int:
    """0 base, 1 joint 1, 2 joint 2 of a per-axis column."""
    return int(col[len(prefix) + 1:]) + (1 if prefix in _JOINTS_ONLY else 0)


def _numeric(series):
    """(x positions, tick labels or None): numbers as they are, anything else by category."""
    if series.dtype.kind in "iuf":
        return series.to_numpy(dtype=float), None
    labels = sorted(series.astype(str).unique())
    return series.astype(str).map({v: i for i, v in enumerate(labels)}).to_numpy(dtype=float), labels


def _log_x(ax, x) -> None:
    x = x[np.isfinite(x)]
    if x.size and x.min() > 0 and x.max() / x.min() >= 20:
        ax.set_xscale("log")


def _positive(v):
    return np.where(np.isfinite(v), np.maximum(np.abs(v), _FLOOR), np.nan)


def _class_value(table, metric: str) -> np.ndarray:
    cols = [metric] if metric in table.columns else _columns(table, metric)
    if not cols:
        return np.full(len(table), np.nan)
    values = np.abs(table[cols].to_numpy(dtype=float))
    return np.where(np.isnan(values).any(axis=1), np.nan, np.nanmax(values, axis=1, initial=0.0))


def _legend_outcomes(ax, table) -> None:
    from matplotlib.lines import Line2D

    present = [k for k in OUTCOME_COLORS if (table["outcome"] == k).any()]
    ax.legend(handles=[Line2D([], [], ls="", marker="o", color=OUTCOME_COLORS[k], label=k.replace("_", " "))
                       for k in present], loc="best")


def _metrics_figure(table, key, path, title, classify):
    t = table.sort_values(key, kind="stable")
    x, labels = _numeric(t[key])
    families = [(p, label) for p, label in FAMILIES if _columns(t, p)]
    fig, axes = _figure(len(families), f"{title}: metrics against {key}")
    colors = t["outcome"].map(OUTCOME_COLORS).to_numpy()
    for ax, (prefix, label) in zip(axes, families):
        for col in _columns(t, prefix):
            y = _positive(t[col].to_numpy(dtype=float))
            ax.plot(x, y, color="0.6", lw=0.8)
            i = _axis(prefix, col)
            ax.scatter(x, y, c=colors, marker=_MARKERS[i], s=22, zorder=3, label=_AXIS[i])
        if prefix == classify["metric"]:
            ax.axhline(classify["converged_below"], color="tab:green", ls="--", lw=0.8)
        ax.set_yscale("log")
        ax.set_ylabel(label)
        ax.set_xlabel(key)
        if labels:
            ax.set_xticks(range(len(labels)), labels)
        else:
            _log_x(ax, x)
    axes[0].legend(loc="best", title="axis (o s ^)", handles=axes[0].collections[:3])
    _legend_outcomes(axes[-1], t)
    return _save(fig, path)


def _grid(table, keys, values):
    """(row labels, column labels, matrix) of ``values`` over the two keys (first = rows)."""
    rows = sorted(table[keys[0]].unique())
    cols = sorted(table[keys[1]].unique())
    m = np.full((len(rows), len(cols)), np.nan)
    for r, c, v in zip(table[keys[0]], table[keys[1]], values):
        m[rows.index(r), cols.index(c)] = v
    return rows, cols, m


def _heatmaps(table, keys, path, title, classify):
    import matplotlib
    from matplotlib.colors import BoundaryNorm, ListedColormap, LogNorm
    from matplotlib.patches import Patch

    fig, (ax_e, ax_o) = _figure(2, f"{title}: {keys[0]} × {keys[1]}", width=_PANEL_W + 0.9)
    metric = classify["metric"]
    value = np.where(table["completed"].astype(bool), _class_value(table, metric), np.nan)  # stopped: blank
    rows, cols, err = _grid(table, keys, _positive(value))
    cmap = matplotlib.colormaps["viridis"].with_extremes(bad="0.88")
    finite = err[np.isfinite(err)]
    norm = LogNorm(finite.min(), finite.max()) if finite.size and finite.max() > finite.min() else None
    im = ax_e.pcolormesh(np.ma.masked_invalid(err), cmap=cmap, norm=norm, shading="flat")
    fig.colorbar(im, ax=ax_e, label=_with_unit(metric, classify) + ", log scale")
    if err.size <= 144:  # small grids: the value in each cell
        for (r, c), v in np.ndenumerate(err):
            ax_e.text(c + 0.5, r + 0.5, f"{v:.2g}" if np.isfinite(v) else "stopped",
                      ha="center", va="center", fontsize=7, color="w" if np.isfinite(v) else "0.3")
    names = list(OUTCOME_COLORS)
    _, _, cls = _grid(table, keys, table["outcome"].map(names.index).to_numpy(dtype=float))
    cmap = ListedColormap([OUTCOME_COLORS[k] for k in names])
    ax_o.pcolormesh(cls, cmap=cmap, norm=BoundaryNorm(np.arange(len(names) + 1) - 0.5, len(names)), shading="flat")
    ax_o.legend(handles=[Patch(color=OUTCOME_COLORS[k], label=k.replace("_", " ")) for k in names],
                loc="upper left", bbox_to_anchor=(1.0, 1.0), frameon=False)
    for ax, what in ((ax_e, metric), (ax_o, "outcome")):
        ax.set_xticks(np.arange(len(cols)) + 0.5, [f"{c:g}" if isinstance(c, float) else str(c) for c in cols],
                      rotation=45 if len(cols) > 5 else 0)
        ax.set_yticks(np.arange(len(rows)) + 0.5, [f"{r:g}" if isinstance(r, float) else str(r) for r in rows])
        ax.set_xlabel(keys[1])
        ax.set_ylabel(keys[0])
        ax.set_title(what)
        ax.grid(False)
    return _save(fig, path)


def _ecdf_figure(table, path, title):
    families = [(p, label) for p, label in FAMILIES if _columns(table, p)]
    fig, axes = _figure(len(families), f"{title}: distribution over {len(table)} runs")
    for ax, (prefix, label) in zip(axes, families):
        for col in _columns(table, prefix):
            v = np.sort(_positive(table[col].to_numpy(dtype=float)))
            v = v[np.isfinite(v)]
            ax.step(v, np.arange(1, v.size + 1) / len(table), where="post", label=_AXIS[_axis(prefix, col)])
        ax.set_xscale("log")
        ax.set_xlabel(label)
        ax.set_ylabel("fraction of runs ≤ x")
        ax.set_ylim(0, 1.02)
        ax.legend(loc="best")
    return _save(fig, path)


def _scatter_figure(table, keys, path, title, classify):
    metric = classify["metric"]
    y = _positive(_class_value(table, metric))
    fig, axes = _figure(len(keys), f"{title}: {metric} (largest axis) against each parameter",
                        ncols=min(len(keys), 4))
    colors = table["outcome"].map(OUTCOME_COLORS).to_numpy()
    for ax, key in zip(axes, keys):
        x, labels = _numeric(table[key])
        ax.scatter(x, y, c=colors, s=10)
        ax.axhline(classify["converged_below"], color="tab:green", ls="--", lw=0.8)
        ax.set_yscale("log")
        ax.set_xlabel(key)
        ax.set_ylabel(_with_unit(metric, classify))
        if labels:
            ax.set_xticks(range(len(labels)), labels)
    _legend_outcomes(axes[0], table)
    return _save(fig, path)
