"""cosim.plots: the result figures from synthetic data (no FMU needed)."""

import struct
import warnings

import numpy as np
import pytest


from flexrobot.visuals.plots import plot_results  # noqa: E402
from flexrobot.visuals import plots  # noqa: E402

PNG = b"\x89PNG\r\n\x1a\n"
ALL = ["tracking.png", "error_log10.png", "base_joint_deformation.png", "modal_coordinates.png",
       "torques.png", "energy.png"]
BOUNDS = {"tau_oj": [220.0, 55.0, 23.0]}


def synthetic(n=2000, t_end=20.0, instances=("plant", "slow", "fast")):
    """Every variable plot_results knows, shaped roughly like a converging ILRCI run."""
    plant, slow, fast = instances
    t = np.linspace(0.0, t_end, n)
    decay = np.exp(-t / 3.0)
    c = {}
    for i, (qd, q0) in enumerate(zip((1.0, 0.8, 1.2), (1.9, 0.7, 0.5))):
        c[f"{slow}.qd_{i}"] = np.full(n, qd)
        c[f"{slow}.qh_{i}"] = qd + 0.05 * decay * np.cos(3 * t)
        c[f"{plant}.q_{i}"] = qd + (q0 - qd) * decay
        c[f"{plant}.dq_{i}"] = -(q0 - qd) / 3.0 * decay
        c[f"{slow}.F_{i}"] = decay * np.sin(t)
        c[f"{slow}.u_rc_{i}"] = 0.1 * np.sin(t)
    c[f"{plant}.q_b"] = 0.01 * decay * np.sin(5 * t)
    c[f"{plant}.dq_b"] = 0.05 * decay * np.cos(5 * t)
    for j in (1, 2):
        c[f"{plant}.sigma_{j}"] = 0.02 * decay * np.sin(9 * t)
        c[f"{plant}.q_m{j}"] = c[f"{plant}.q_{j}"] + c[f"{plant}.sigma_{j}"]
        c[f"{plant}.dq_m{j}"] = np.zeros(n)
        for k in (1, 2):
            c[f"{plant}.delta_{j}{k}"] = 0.01 / k * decay * np.sin((4 + 6 * k) * t)
            c[f"{plant}.ddelta_{j}{k}"] = np.zeros(n)
        c[f"{slow}.tau_ns{j}"] = 30 * np.tanh(decay * np.sin(t)) + np.sign(np.sin(80 * t))
        c[f"{fast}.tau_m{j}"] = 20 * decay * np.sin(2 * t)
        c[f"{fast}.tau_nf{j}"] = 3 * decay * np.sin(11 * t)
    c[f"{slow}.tau_0"] = 150 * np.tanh(3 * decay * np.cos(t))
    c[f"{plant}.x_e"] = np.cos(t)
    c[f"{plant}.y_e"] = np.sin(t)
    c[f"{plant}.E_total"] = 50 * (1 - decay)
    return t, c


def assert_png(path):
    data = path.read_bytes()
    assert data[:8] == PNG, path
    width, height = struct.unpack(">II", data[16:24])  # IHDR
    assert 400 <= width <= 2000 and 200 <= height <= 2500, (path.name, width, height)
    assert len(data) > 5000, (path.name, len(data))


@pytest.fixture(autouse=True)
def no_pyplot_figures():
    import matplotlib.pyplot as plt

    before = plt.get_fignums()
    yield
    assert plt.get_fignums() == before



@pytest.mark.slow
def test_all_signals_write_all_figures(tmp_path):
    t, c = synthetic()
    files = plot_results(t, c, tmp_path, bounds=BOUNDS, title="synthetic")
    assert [f.name for f in files] == ALL
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(ALL)
    for f in files:
        assert f.parent == tmp_path
        assert_png(f)


def test_out_dir_is_created(tmp_path):
    t, c = synthetic(n=200)
    out = tmp_path / "a" / "b"
    files = plot_results(t, c, str(out))
    assert files and all(f.exists() and f.parent == out for f in files)


def test_instance_names_do_not_matter(tmp_path):
    t, c = synthetic(n=300, instances=("robot", "ilrc", "lqr"))
    assert [f.name for f in plot_results(t, c, tmp_path)] == ALL


def test_only_the_relevant_figures(tmp_path):
    t, c = synthetic(n=300)
    few = {k: v for k, v in c.items() if k.split(".", 1)[1] in ("q_0", "qd_0", "tau_m1", "E_total")}
    files = plot_results(t, few, tmp_path, bounds=BOUNDS)
    assert [f.name for f in files] == ["tracking.png", "error_log10.png", "torques.png", "energy.png"]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(f.name for f in files)
    for f in files:
        assert_png(f)


def test_error_needs_both_actual_and_desired(tmp_path):
    t, c = synthetic(n=300)
    files = plot_results(t, {"plant.q_1": c["plant.q_1"]}, tmp_path)
    assert [f.name for f in files] == ["tracking.png"]


def test_modal_coordinates_alone(tmp_path):
    t, c = synthetic(n=300)
    files = plot_results(t, {"plant.delta_21": c["plant.delta_21"]}, tmp_path)
    assert [f.name for f in files] == ["modal_coordinates.png"]


def test_nothing_known_writes_nothing(tmp_path):
    t, c = synthetic(n=300)
    unknown = {"plant.x_e": c["plant.x_e"], "slow.F_0": c["slow.F_0"], "other.whatever": t}
    assert plot_results(t, unknown, tmp_path) == []
    assert plot_results(t, {}, tmp_path) == []
    assert plot_results(np.array([]), {}, tmp_path) == []
    assert list(tmp_path.iterdir()) == []


def test_non_finite_values_do_not_fail(tmp_path):
    t, c = synthetic()
    k = t > 12.0
    with np.errstate(over="ignore"):
        for key, y in c.items():
            y = y.copy()
            y[k] *= np.exp(np.minimum((t[k] - 12.0) * 50, 1000))  # blows up to inf
            y[t > 15.0] = np.nan
            c[key] = y
    c["plant.q_1"][300] = np.inf
    c["plant.q_2"][:] = np.nan  # a column with nothing finite
    c["slow.qd_1"][100:200] = -np.inf
    c["slow.tau_0"][5] = 1e300
    c["plant.E_total"][0] = 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no RuntimeWarning from log10(0), inf - inf, ...
        files = plot_results(t, c, tmp_path, bounds={"tau_oj": [220.0, None, float("nan")]}, title="diverged")
    assert [f.name for f in files] == ALL
    for f in files:
        assert_png(f)


def test_divergence_time():
    t, c = synthetic(n=1000)
    c["plant.q_b"][600:] = np.nan
    c["slow.tau_0"][700:] = np.inf
    c["plant.q_1"][100] = np.nan  # an isolated NaN is not a divergence
    ts, sig, t_bad = plots._prepare(t, c)
    assert t_bad == pytest.approx(t[600])
    assert np.isnan(sig["q_b"][600:]).all() and np.isfinite(sig["q_b"][:600]).all()
    _, _, none = plots._prepare(*synthetic(n=100))
    assert none is None


def test_non_finite_times_and_short_columns(tmp_path):
    t, c = synthetic(n=500)
    t = t.copy()
    t[-3:] = np.nan
    c["plant.q_0"] = c["plant.q_0"][:400]
    c["slow.qd_0"] = list(c["slow.qd_0"])  # any sequence
    files = plot_results(t, c, tmp_path)
    assert [f.name for f in files] == ALL


def test_exact_zero_error(tmp_path):
    t = np.linspace(0, 1, 50)
    c = {"p.q_0": np.ones(50), "s.qd_0": np.ones(50)}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        files = plot_results(t, c, tmp_path)
    assert [f.name for f in files] == ["tracking.png", "error_log10.png"]


def test_bounds_are_drawn_dashed():
    ts = np.linspace(0, 1, 20)
    from matplotlib.figure import Figure

    seen = []
    real = Figure.savefig

    def spy(fig, *a, **kw):  # record the dashed horizontal lines of the torque panels
        if str(a[0]).endswith("torques.png"):
            for ax in fig.axes:
                seen.append(sorted(float(ln.get_ydata()[0]) for ln in ax.get_lines() if ln.get_linestyle() == "--"))
        return real(fig, *a, **kw)

    import tempfile
    with tempfile.TemporaryDirectory() as d, pytest.MonkeyPatch.context() as mp:
        mp.setattr(Figure, "savefig", spy)
        plot_results(ts, {"s.tau_0": ts, "s.tau_ns1": ts, "s.tau_ns2": ts, "f.tau_m1": ts}, d,
                     bounds={"tau_oj": [220.0, 55.0, 23.0]})
    assert seen == [[-220.0, 220.0], [-55.0, 55.0], [-23.0, 23.0], []]


def test_decimation_keeps_extremes():
    t = np.linspace(0, 200, 20001)
    y = np.sin(t)
    y[12345], y[777] = 7.0, -5.0
    y[15000:] = np.nan
    td, yd = plots._decimate(t, y)
    assert td.size <= plots.MAX_POINTS + 20
    assert np.nanmax(yd) == 7.0 and np.nanmin(yd) == -5.0
    assert np.all(np.diff(td) >= 0)
    assert np.isnan(yd[td > t[15020]]).all()
    short = np.arange(10.0)
    assert plots._decimate(short, short)[0] is short



@pytest.mark.slow
def test_repeated_calls_leak_no_pyplot_figures(tmp_path):
    import matplotlib.pyplot as plt

    t, c = synthetic(n=500)
    for k in range(2):
        plot_results(t, c, tmp_path / str(k), bounds=BOUNDS)
        assert plt.get_fignums() == []



@pytest.mark.slow
def _spied(figure_name, **call):
    """The axes of one figure as plot_results leaves them, caught at savefig."""
    import tempfile

    from matplotlib.figure import Figure

    caught, real = [], Figure.savefig

    def spy(fig, *a, **kw):
        if str(a[0]).endswith(figure_name):
            caught.extend(fig.axes)
        return real(fig, *a, **kw)

    with tempfile.TemporaryDirectory() as d, pytest.MonkeyPatch.context() as mp:
        mp.setattr(Figure, "savefig", spy)
        plot_results(out_dir=d, **call)
    return caught


def test_a_signal_with_an_envelope_is_drawn_as_its_band_under_its_mean():
    t = np.linspace(0, 1, 101)
    lo, hi, mean = -np.ones(101), np.ones(101) * 3, np.ones(101)
    ax = _spied("energy.png", times=t, columns={"p.E_total": mean}, envelope={"p.E_total": (lo, hi, mean)})[0]
    band = ax.collections[0].get_paths()[0].vertices  # fill_between: one polygon
    assert band[:, 1].min() == -1.0 and band[:, 1].max() == 3.0
    assert [line.get_label() for line in ax.get_lines()] == ["total energy E, mean"]
    np.testing.assert_array_equal(ax.get_lines()[0].get_ydata(), mean)
    assert ax.get_legend_handles_labels()[1][0] == "min-max per 10 ms"


def test_small_values_are_drawn_scaled_with_the_power_of_ten_in_the_label_and_no_offset_text():
    t = np.linspace(0, 1, 50)
    axes = _spied("modal_coordinates.png", times=t, columns={"p.delta_11": 0.02 * np.sin(t), "p.delta_12": 4e-4 * np.sin(9 * t)})
    assert [ax.get_ylabel() for ax in axes] == ["δ₁₁ (m)", "δ₁₂ (10⁻⁴ m)"]
    assert np.abs(axes[1].get_lines()[0].get_ydata()).max() == pytest.approx(4 * np.abs(np.sin(9 * t)).max())
    for ax in axes:
        ax.figure.canvas.draw()
        assert ax.yaxis.get_offset_text().get_text() == ""


def test_the_tracking_error_is_drawn_on_a_log_axis_with_the_unit_on_the_quantity():
    t = np.linspace(0, 1, 50)
    ax = _spied("error_log10.png", times=t, columns={"p.q_0": np.exp(-t), "s.qd_0": np.zeros(50)})[0]
    assert ax.get_yscale() == "log" and ax.get_ylabel() == "|e₀| (rad)"


def test_the_last_time_tick_fits_in_the_figure():
    t = np.linspace(0, 20, 2001)
    ax = _spied("tracking.png", times=t, columns={"p.q_0": np.sin(t)})[0]
    fig = ax.figure
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    right = max(label.get_window_extent(renderer).x1 for label in ax.get_xticklabels() if label.get_text())
    assert right <= fig.bbox.x1
