"""flexrobot.visuals: the animation's geometry against the plant's kinematics (eq. 1), its frames,
the run hook and the command line; the report pages parsed (html.parser). No FMU needed."""

import base64
import csv
import json
import math
import sys
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from conftest import require
from flexrobot.cli import main
from flexrobot.contract import ResultsError, UsageError
from flexrobot.plant import (base_position, end_effector_position, joint_positions,
                             link_deflection, rest_state)
from flexrobot.plant.declaration import COORDINATES, INITIAL_STATE
from flexrobot.plant.params import DEFAULT_PARAMS, PlantParams
from flexrobot.robot.animation import animate_results, read_results, run_animation, run_parameters
from flexrobot.visuals import animate, draw, report
from flexrobot.visuals.animate import default_scales, frame_times, robot_shape

STATES = [
    INITIAL_STATE[:10],
    np.array([0.02, 1.0, 0.8, 1.2, 0.016, -4e-4, 5e-3, 7e-4, 0.9, 1.1]),
    np.array([-0.01, -2.5, 2.0, -1.4, -0.03, 0.01, 0.02, -0.015, 1.7, -1.5]),
]
OTHER = PlantParams(m_0=60.0, l_0=1.0, l_1=1.2, l_2=2.0, J_0=25.0, rho_1=2.0)


def _eq1(x, params, link, s, scale):
    """p_i(s) of eq. 1 from the angles, by hand: O_i + s e_i + scale v_i(s) e_i'."""
    th = np.cumsum(x[1:4])
    l = (params.l_1, params.l_2)[link - 1]
    e = np.array([math.cos(th[link]), math.sin(th[link])])
    n = np.array([-e[1], e[0]])
    d = x[4:6] if link == 1 else x[6:8]
    v = d[0] * np.sin(np.pi * s / l) + d[1] * np.sin(2 * np.pi * s / l)
    return joint_positions(x, params)[link - 1] + np.outer(s, e) + scale * np.outer(v, n)


# ---- geometry ------------------------------------------------------------------------------------

@pytest.mark.parametrize("params", [DEFAULT_PARAMS, OTHER], ids=["paper", "other"])
@pytest.mark.parametrize("k", range(len(STATES)))
@pytest.mark.parametrize("scale", [1.0, 30.0])
def test_drawn_links_are_eq1_and_positions_the_plants(params, k, scale):
    x = STATES[k]
    shape = robot_shape(x, params, scale=scale, n=17)
    for link, length in ((1, params.l_1), (2, params.l_2)):
        s = np.linspace(0.0, length, 17)
        np.testing.assert_allclose(shape.links[link - 1], _eq1(x, params, link, s, scale), atol=1e-12)
        # the drawn offset from the chord is scale * link_deflection, the plant's v_i(s)
        o = shape.joints[link - 1]
        e = (shape.links[link - 1][-1] - o) / length
        off = (shape.links[link - 1] - o) @ np.array([-e[1], e[0]])
        np.testing.assert_allclose(off, scale * link_deflection(x, link, s, params), atol=1e-12)
    np.testing.assert_array_equal(shape.joints, joint_positions(x, params))
    np.testing.assert_array_equal(shape.tip, end_effector_position(x, params))
    np.testing.assert_array_equal(shape.base, base_position(x, params))
    np.testing.assert_allclose(shape.links[0][-1], shape.joints[1], atol=1e-12)
    np.testing.assert_allclose(shape.links[1][-1], shape.tip, atol=1e-12)


@pytest.mark.parametrize("k", range(len(STATES)))
def test_base_spring_and_rotor_ticks(k):
    x = STATES[k]
    shape = robot_shape(x, OTHER, joint_scale=3.0)
    # the spring runs from r_0 to O_1, of length l_0 + q_b, along e_0 (attitude q_0)
    spring = draw.spring_points(shape.base, shape.joints[0], 0.05)
    np.testing.assert_array_equal(spring[0], shape.base)
    np.testing.assert_array_equal(spring[-1], shape.joints[0])
    along = shape.joints[0] - shape.base
    assert np.hypot(*along) == pytest.approx(OTHER.l_0 + x[0], abs=1e-12)
    assert math.atan2(along[1], along[0]) == pytest.approx(math.remainder(x[1], 2 * math.pi), abs=1e-12)
    # the base square: side sqrt(6 J_0 / m_0), centred at r_0, sides along e_0
    side = math.sqrt(6 * OTHER.J_0 / OTHER.m_0)
    edges = np.diff(shape.base_outline, axis=0)
    np.testing.assert_allclose(np.hypot(*edges.T), side, atol=1e-12)
    np.testing.assert_allclose(shape.base_outline[:4].mean(axis=0), shape.base, atol=1e-12)
    assert edges[0] @ [-along[1], along[0]] == pytest.approx(0.0, abs=1e-12)  # an edge along e_0
    # the rotor tick at O_i: absolute angle th_i + K_sigma (q_mi - q_i)
    th = np.cumsum(x[1:4])
    for i in (0, 1):
        a = th[i + 1] + 3.0 * (x[8 + i] - x[2 + i])
        np.testing.assert_allclose(shape.rotors[i], [math.cos(a), math.sin(a)], atol=1e-12)


def test_frame_times():
    np.testing.assert_allclose(frame_times(0.0, 2.0, 20, 1.0), np.arange(41) * 0.05, atol=1e-15)
    assert frame_times(0.0, 2.0, 20, 0.5).size == 81
    assert frame_times(1.0, 3.02, 10, 1.0)[-1] == pytest.approx(3.0)
    assert frame_times(0.0, 3.02, 10, 1.0).size == 31
    np.testing.assert_allclose(frame_times(0.5, 20.0, 4, 5.0), 0.5 + 1.25 * np.arange(16))
    assert frame_times(0.0, 0.0, 20, 1.0).tolist() == [0.0]


def test_default_scales():
    states = np.tile(rest_state([1.9, 0.7, 0.5])[:10], (5, 1))
    assert default_scales(states, DEFAULT_PARAMS) == (1.0, 1.0)  # nothing to magnify
    states[2, 4] = 0.01           # v_1 peaks at 0.01 m: 5 % of 1.5 m is 7.5 times that
    states[3, 8] += -0.01         # |sigma_1| = 0.01 rad: 15 degrees is 26.2 times that
    assert default_scales(states, DEFAULT_PARAMS) == (5.0, 20.0)
    states[1, 6] = 0.2            # link 2 deflects by 0.2 m: a K of 0.375 is never used
    assert default_scales(states, DEFAULT_PARAMS)[0] == 1.0


# ---- a results folder made by hand -------------------------------------------------------------------

def _results(folder: Path, t_end=1.0, drop=(), plant=True, name="hand-made"):
    """results.csv (plant coordinates moving, slow.qd_*) and summary.json, 0.01 s apart."""
    t = np.round(np.arange(0.0, t_end + 1e-9, 0.01), 10)
    x0 = INITIAL_STATE[:10]
    cols = {}
    for i, n in enumerate(COORDINATES):
        cols[f"plant.{n}"] = x0[i] + (0.3 if n.startswith("q_") else 0.01) * np.sin(3 * t + i)
    for i, qd in enumerate((1.0, 0.8, 1.2)):
        cols[f"slow.qd_{i}"] = np.full(t.size, qd)
    cols = {k: v for k, v in cols.items() if k.split(".", 1)[1] not in drop}
    folder.mkdir(parents=True, exist_ok=True)
    np.savetxt(folder / "results.csv", np.column_stack([t, *cols.values()]), delimiter=",",
               header=",".join(["time", *cols]), comments="")
    summary = {"scenario": name, "source": "<scenario>", "overrides": {}}
    if plant:
        summary["plant"] = {"instance": "plant", "parameters": {"l_1": 1.2, "l_2": 2.0}}
    (folder / "summary.json").write_text(json.dumps(summary))
    return t, cols


def test_gif_has_one_frame_per_frame_time(tmp_path):
    _results(tmp_path / "run")
    anim = animate_results(tmp_path / "run", fps=10, speed=0.5)
    assert anim.path == tmp_path / "run" / "animation.gif"
    assert anim.frames == 21 and anim.parameters == "summary.json"
    with Image.open(anim.path) as im:
        assert im.format == "GIF" and im.size == animate.SIZE == (640, 480)
        assert im.n_frames == 21
        assert im.info["duration"] == 100 and im.info["loop"] == 0
        first = np.asarray(im.convert("RGB"))
        im.seek(20)
        last = np.asarray(im.convert("RGB"))
    assert (first != last).any(axis=2).sum() > 500  # the robot moved
    assert len(np.unique(first.reshape(-1, 3), axis=0)) > 20  # drawn, not blank


def test_gif_at_other_rates_and_the_stated_scales(tmp_path):
    _results(tmp_path / "run", t_end=0.5)
    anim = animate_results(tmp_path / "run", tmp_path / "x" / "slow.gif", fps=8, speed=0.25,
                           scale=7.0, joint_scale=2.0)
    assert (anim.frames, anim.scale, anim.joint_scale) == (17, 7.0, 2.0)  # 0.5 s at 1/32 s
    with Image.open(tmp_path / "x" / "slow.gif") as im:
        assert im.n_frames == 17
        durations = []
        for k in range(17):
            im.seek(k)
            durations.append(im.info["duration"])
    # GIF counts hundredths: 1/8 s alternates 12 and 13, frame k starting within 5 ms of k/8 s
    assert durations == animate.gif_durations(17, 8) == [120, 130, 130, 120] * 4 + [120]
    assert all(abs(sum(durations[:k]) - 125 * k) <= 5 for k in range(18))


def test_missing_variables_are_one_error_line(tmp_path, capsys):
    _results(tmp_path / "run", drop=("q_m2", "delta_22"))
    with pytest.raises(ResultsError, match=r"the results lack plant\.delta_22, plant\.q_m2$"):
        animate_results(tmp_path / "run")
    assert main(["animate", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {tmp_path / 'run'}: ") and "plant.q_m2" in err[0]
    assert not (tmp_path / "run" / "animation.gif").exists()


@pytest.mark.parametrize("args,message", [
    (["--out", "a.avi"], "the animation is written as .gif or .mp4"),
    (["--fps", "0"], "--fps 0.0: must be a finite positive number"),
    (["--fps", "60"], "--fps 60: a GIF shows at most 50 frames per second"),
    (["--speed", "nan"], "--speed nan: must be a finite positive number"),
    (["--scale", "-2"], "--scale -2.0: must be a finite positive number"),
])
def test_bad_options_are_one_error_line(tmp_path, capsys, args, message):
    _results(tmp_path / "run")
    assert main(["animate", str(tmp_path / "run"), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and message in err[0]


def test_not_a_results_folder(tmp_path, capsys):
    assert main(["animate", str(tmp_path / "none")]) == 2
    assert capsys.readouterr().err.strip() == f"error: {tmp_path / 'none'}: not a results folder (no such folder)"
    (tmp_path / "empty").mkdir()
    with pytest.raises(ResultsError, match="cannot read results.csv"):
        animate_results(tmp_path / "empty")


def test_cli_writes_the_animation(tmp_path, capsys):
    _results(tmp_path / "run", t_end=0.3)
    assert main(["animate", str(tmp_path / "run"), "--out", str(tmp_path / "a.gif"), "--fps", "10"]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"wrote {tmp_path / 'a.gif'} (4 frames at 10 fps, 1 s per second; link deflection x")
    with Image.open(tmp_path / "a.gif") as im:
        assert im.n_frames == 4


def test_mp4_without_imageio_ffmpeg_names_the_package(tmp_path, monkeypatch):
    _results(tmp_path / "run", t_end=0.2)
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # import fails
    with pytest.raises(UsageError, match="MP4 needs the package imageio-ffmpeg"):
        animate_results(tmp_path / "run", tmp_path / "a.mp4")


def test_mp4_where_imageio_ffmpeg_is_installed(tmp_path):
    require("ffmpeg")
    import imageio_ffmpeg as ffmpeg

    _results(tmp_path / "run", t_end=0.5)
    anim = animate_results(tmp_path / "run", tmp_path / "a.mp4", fps=10)
    assert anim.frames == 6
    assert ffmpeg.count_frames_and_secs(str(tmp_path / "a.mp4"))[0] == 6


# ---- where the plant parameters come from ---------------------------------------------------

def test_parameters_from_the_summary_the_scenario_or_the_defaults():
    params, origin = run_parameters({"plant": {"instance": "p", "parameters": {"l_1": 1.2, "k_b": 800.0}}})
    assert (params.l_1, params.k_b, params.l_2, origin) == (1.2, 800.0, 1.5, "summary.json")
    # an older summary.json without "plant": the scenario read again, with the overrides
    params, origin = run_parameters({"source": "paper-ilrci", "overrides": {"plant.l_2": 1.1}})
    assert params.l_2 == 1.1 and params.l_1 == 1.5 and origin == "the scenario paper-ilrci"
    params, origin = run_parameters({"plant": None})
    assert params == DEFAULT_PARAMS and origin.startswith("the paper's defaults")


def test_plant_record_of_a_builtin_plant_and_of_an_fmu_file():
    from types import SimpleNamespace

    from flexrobot.contract import VarInfo
    from flexrobot.robot.record import plant_record
    from flexrobot.robot import load_scenario
    from flexrobot.cosim.scenario.spec import ComponentSpec

    record = plant_record(load_scenario("paper-ilrci", {"plant.k_b": 700.0}))
    assert record["instance"] == "plant"
    assert record["parameters"] == {**{f: getattr(DEFAULT_PARAMS, f) for f in record["parameters"]}, "k_b": 700.0}
    # an FMU file with the plant's parameters (start values from its model description) and outputs
    variables = {n: VarInfo(n, "parameter", start=getattr(DEFAULT_PARAMS, n)) for n in record["parameters"]}
    variables["l_0"] = VarInfo("l_0", "parameter", start=1.4)
    variables["printed_modal_stiffness"] = VarInfo("printed_modal_stiffness", "parameter", "Boolean", start="true")
    variables.update({n: VarInfo(n, "output") for n in COORDINATES})
    other = ComponentSpec("ctl", "/x/Other.fmu", False, {})
    robot = ComponentSpec("robot", "/x/FlexibleSpaceRobot.fmu", False, {"l_1": 1.1})
    scenario = SimpleNamespace(components={"ctl": other, "robot": robot},
                               variables={"ctl": {"l_1": VarInfo("l_1", "parameter")}, "robot": variables})
    record = plant_record(scenario)
    assert record["instance"] == "robot"
    p = record["parameters"]
    assert (p["l_0"], p["l_1"], p["l_2"], p["printed_modal_stiffness"]) == (1.4, 1.1, 1.5, True)
    assert plant_record(SimpleNamespace(components={"ctl": other}, variables={"ctl": {}})) is None


def test_the_animation_uses_the_runs_lengths(tmp_path):
    _results(tmp_path / "run")
    times, columns, summary = read_results(tmp_path / "run")
    params, _ = run_parameters(summary)
    x = np.array([columns[f"plant.{n}"][0] for n in COORDINATES])
    shape = robot_shape(x, params)
    assert np.hypot(*(shape.tip - shape.joints[1])) == pytest.approx(2.0, abs=1e-12)
    assert np.hypot(*(shape.joints[1] - shape.joints[0])) == pytest.approx(1.2, abs=1e-12)


# ---- the run hook --------------------------------------------------------------------------------


@pytest.mark.slow
def test_a_run_writes_its_animation_and_report(tmp_path):
    from flexrobot.robot import run_scenario

    few = {"experiment.stop_time": 0.2, "output.variables": ["slow.tau_0"], "output.animation": True,
           "plant.l_2": 1.3}
    summary = run_scenario("paper-ilrci", few, out_dir=tmp_path, engine="direct", checks=False)
    assert summary["plant"]["instance"] == "plant" and summary["plant"]["parameters"]["l_2"] == 1.3
    assert summary["animation"] == {"file": "animation.gif", "frames": 5, "fps": 20.0, "speed": 1.0,
                                    "scale": summary["animation"]["scale"],
                                    "joint_scale": summary["animation"]["joint_scale"],
                                    "parameters": "summary.json"}
    assert summary["files"][-2:] == ["animation.gif", "report.html"]
    header = (tmp_path / "results.csv").read_text().splitlines()[0].split(",")
    assert {f"plant.{n}" for n in COORDINATES} <= set(header)  # recorded for the animation
    with Image.open(tmp_path / "animation.gif") as im:
        assert im.n_frames == 5
    assert json.loads((tmp_path / "summary.json").read_text())["files"] == summary["files"]
    page = _parse((tmp_path / "report.html").read_text())
    assert page.media("image/gif") == [(tmp_path / "animation.gif").read_bytes()]
    quiet = run_scenario("paper-ilrci", {"experiment.stop_time": 0.05}, out_dir=tmp_path / "q",
                         engine="direct", plots=False)
    assert "animation" not in quiet and quiet["files"] == ["results.csv", "envelope.csv", "summary.json", "report.html"]


def test_a_run_whose_plant_cannot_be_drawn_says_why(tmp_path):
    t, cols = _results(tmp_path / "run", t_end=0.1, drop=("q_b",))
    entry = run_animation(tmp_path / "run" / "animation.gif", t, cols, {"plant": None})
    assert entry == {"error": f"{tmp_path / 'run'}: the animation needs the plant's coordinates; "
                              "the results lack plant.q_b"}
    assert not (tmp_path / "run" / "animation.gif").exists()
    page = _parse(report.render_report(tmp_path / "run", {"animation": entry}, ["results.csv"]))
    assert f"Not written: {entry['error']}" in "".join(page.text)


# ---- the report pages, parsed ------------------------------------------------------------------

class _Page(HTMLParser):
    """Tags with their attributes, the text, and the cells of each table row."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.tags, self.text, self.rows, self._row, self._cell = [], [], [], None, None

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))
        if tag == "tr":
            self._row = []
        elif tag in ("td", "th") and self._row is not None:
            self._cell = []

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self._row.append("".join(self._cell).strip())
            self._cell = None
        elif tag == "tr" and self._row is not None:
            self.rows.append(self._row)
            self._row = None

    def handle_data(self, data):
        self.text.append(data)
        if self._cell is not None:
            self._cell.append(data)

    def refs(self):
        return [(t, k, v) for t, a in self.tags for k, v in a.items() if k in ("src", "href")]

    def media(self, mime):
        prefix = f"data:{mime};base64,"
        return [base64.b64decode(v[len(prefix):]) for _, k, v in self.refs() if v.startswith(prefix)]


def _parse(text: str) -> _Page:
    page = _Page()
    page.feed(text)
    page.close()
    return page


def _self_contained(page: _Page):
    ids = {a["id"] for _, a in page.tags if "id" in a}
    for tag, key, value in page.refs():
        assert value.startswith("data:") or (value.startswith("#") and value[1:] in ids), (tag, key, value[:60])
    assert not any(t in ("script", "link", "iframe", "object", "embed", "base") for t, _ in page.tags)


EVIL = '<script>alert("x")</script> & <img src="http://example.org/x.png">'


def _png(path: Path, colour) -> bytes:
    Image.new("RGB", (40, 30), colour).save(path)
    return path.read_bytes()


def _summary():
    return {
        "scenario": f"evil {EVIL}", "description": f"a description {EVIL}\nsecond line",
        "source": "/x/evil.toml", "overrides": {f"slow.{EVIL}": 1.0, "experiment.stop_time": 2},
        "engine": "direct", "completed": False, "stop_reason": f"plant at t = 1 s: {EVIL}",
        "failed_component": "plant", "t_end": 1.0, "steps": 1000, "wall_time_s": 0.5, "passed": False,
        "metrics": {"final_error": [0.1, 0.01, 0.02], "rms_error": [0.5, 0.05, 0.3],
                    "peak_tau_oj": [146.2, 21.5, 13.4], "tau_oj_bound": [242.0, 60.5, 25.3],
                    "tau_oj_within_bound": True, "peak_tau_m": [8072.3, 3957.7],
                    "peak_deformation": {"q_b": 0.027, "delta_11": 0.016},
                    "rms_deformation": {"q_b": 0.014, "delta_11": 0.0036}},
        "checks": [{"name": f"check A {EVIL}", "status": "pass", "passed": True, "value": 1.5, "detail": "ok"},
                   {"name": "check B", "status": "fail", "passed": False, "value": 9.0, "detail": f"too big {EVIL}"},
                   {"name": "check C", "status": "skipped", "passed": None, "detail": "the run ends at t = 2 s"}],
        "plant": {"instance": "plant", "parameters": {"m_0": 40.0, "l_2": 1.3}},
        "coupling": {"algorithm": "gauss-seidel", "order": ["slow", "fast", "plant"],
                     "connections": [{"connection": "plant.q_0 -> slow.q_0", "delay_steps": 0},
                                     {"connection": "slow.tau_0 -> plant.tau_0", "delay_steps": 1,
                                      "breaks_loop": True}]},
        "experiment": {"start_time": 0.0, "stop_time": 2.0, "step_size": 0.001, "algorithm": "gauss-seidel"},
        "animation": {"file": "animation.gif", "frames": 3, "fps": 20.0, "speed": 1.0, "scale": 5.0,
                      "joint_scale": 1.0, "parameters": "summary.json"},
    }


def test_run_report_holds_every_check_and_image_and_nothing_outside(tmp_path):
    pngs = [_png(tmp_path / n, c) for n, c in (("tracking.png", "red"), ("torques.png", "blue"))]
    Image.new("P", (20, 20)).save(tmp_path / "animation.gif")
    files = ["results.csv", "summary.json", "tracking.png", "torques.png", "animation.gif"]
    path = report.write_report(tmp_path, _summary(), files)
    html = path.read_text()
    page = _parse(html)
    _self_contained(page)
    assert "<script>" not in html and "<img src=\"http" not in html  # user text escaped
    text = "".join(page.text)
    assert f"evil {EVIL}" in text and f"too big {EVIL}" in text and f"slow.{EVIL} = 1.0" in text
    checks = [r for r in page.rows if r and r[0] in ("pass", "fail", "skipped")]
    assert checks == [["pass", f"check A {EVIL}", "1.5", "ok"], ["fail", "check B", "9", f"too big {EVIL}"],
                      ["skipped", "check C", "–", "the run ends at t = 2 s"]]
    assert page.media("image/png") == pngs
    assert page.media("image/gif") == [(tmp_path / "animation.gif").read_bytes()]
    rows = {r[0]: r[1:] for r in page.rows if r}
    assert rows["eq. 49 bound k0 + k1 + k2 + γ"] == ["N·m", "242", "60.5", "25.3"]
    assert rows["peak |τoj| (τ0, τns1, τns2)"] == ["N·m", "146.2", "21.5", "13.4"]
    assert rows["slow.tau_0 -> plant.tau_0"] == ["1", "yes"]
    assert rows["evaluation order"] == ["slow → fast → plant"]
    assert rows["l_2"] == ["m", "1.3", "changed (paper: 1.5)"]
    assert rows["outcome"] == ["stopped"]


def test_run_report_without_figures_or_animation(tmp_path):
    summary = {"scenario": "bare", "completed": True, "passed": True, "checks": [], "metrics": {}}
    page = _parse(report.render_report(tmp_path, summary, ["results.csv", "summary.json"]))
    _self_contained(page)
    text = " ".join(page.text)
    assert "No checks were evaluated." in text and "No figures were written." in text
    assert not page.media("image/png") and "Not recorded (summary.json of an earlier flexrobot)." in text


def _sweep_folder(folder: Path):
    folder.mkdir()
    header = ["run", "plant.k_b", "slow.Qs_ddelta", "completed", "passed", "stop_reason", "t_end",
              "wall_time_s", "final_error_0"]
    rows = [[0, 700, 100, True, True, "reached stop time", 5, 1.5, 0.01],
            [1, 800, 100, True, False, "reached stop time", 5, 1.7, 0.04],
            [2, 900, 300, False, False, f"plant at t = 2 s: {EVIL}", 2, 0.9, ""],
            [3, 1000, 300, True, True, "reached stop time", 5, 1.6, 0.02]]
    with open(folder / "runs.csv", "w", newline="") as f:  # as pandas' to_csv writes it
        csv.writer(f).writerows([header, *rows])
    sweep = {"name": f"map {EVIL}", "description": "a small sweep", "scenario": "paper-ilrci",
             "set": {"experiment.stop_time": 5.0}, "design": {"kind": "grid"},
             "parameters": {"plant.k_b": [700, 800, 900, 1000]},
             "counts": {"runs": 4, "completed": 3, "passed": 2}, "wall_time_s": 6.5,
             "checks": [{"name": "most converge", "status": "fail", "passed": False, "detail": "2 of 4"}]}
    (folder / "sweep.json").write_text(json.dumps(sweep))
    pngs = [_png(folder / "k_b.png", "green"), _png(folder / "error.png", "black")]
    return sweep, pngs


def test_sweep_report_from_a_hand_made_sweep_folder(tmp_path):
    sweep, pngs = _sweep_folder(tmp_path / "sweep")
    path = report.write_sweep_report(tmp_path / "sweep", tmp_path / "sweep" / "runs.csv", sweep,
                                     ["k_b.png", "error.png"])
    assert path == tmp_path / "sweep" / "report.html"
    html = path.read_text()
    page = _parse(html)
    _self_contained(page)
    assert "<script>" not in html and "<img src=\"http" not in html
    assert page.media("image/png") == pngs
    runs = [r for r in page.rows if len(r) == 9 and r[0] in "0123"]
    assert [r[0] for r in runs] == ["0", "1", "2", "3"] and runs[2][5] == f"plant at t = 2 s: {EVIL}"
    summary = {r[0]: r[1:] for r in page.rows if len(r) == 7}
    assert summary["plant.k_b"] == ["4", "700", "850", "850", "1000", ""]
    assert summary["final_error_0"][:5] == ["3", "0.01", "0.02", "0.0233333", "0.04"]
    assert summary["completed"][-1] == "yes: 3, no: 1"
    overview = {r[0]: r[1] for r in page.rows if len(r) == 2}
    assert (overview["runs"], overview["completed"], overview["passed"]) == ("4", "3", "2")
    assert overview["wall_time_s"] == "6.5" and overview["set"] == '{"experiment.stop_time": 5.0}'
    assert summary["passed"][-1] == "yes: 2, no: 2" and summary["stop_reason"][-1].startswith("reached stop time: 3, ")
    assert ["fail", "most converge", "–", "2 of 4"] in page.rows


def test_sweep_report_takes_a_dataframe_or_rows_alike(tmp_path):
    sweep, _ = _sweep_folder(tmp_path / "sweep")
    columns, rows = report._rows(tmp_path / "sweep" / "runs.csv")

    class Frame:  # what the report uses of a pandas DataFrame
        def __init__(self):
            self.columns = columns

        def to_dict(self, orient):
            assert orient == "records"
            return rows

    html = report.render_sweep_report(tmp_path / "sweep", rows, sweep, ["k_b.png"])
    assert report.render_sweep_report(tmp_path / "sweep", Frame(), sweep, ["k_b.png"]) == html
