"""report.html as a person sees it: opened in real headless Chromium, it loads with no console
error and no network request, every image decodes, and a screenshot shows the figures."""

import io

import numpy as np
import pytest
from PIL import Image

from cdp import Browser
from conftest import require
from flexrobot.plant.declaration import COORDINATES, INITIAL_STATE
from flexrobot.visuals.animate import write_animation
from flexrobot.visuals.plots import plot_results
from flexrobot.visuals.report import write_report

def _run_folder(folder):
    """A results folder as a run leaves it: figures, animation, summary with every kind of check."""
    t = np.linspace(0.0, 1.0, 101)
    cols = {f"plant.{n}": INITIAL_STATE[i] + (0.2 if n.startswith("q_") else 0.01) * np.sin(4 * t + i)
            for i, n in enumerate(COORDINATES)}
    for i, qd in enumerate((1.0, 0.8, 1.2)):
        cols[f"slow.qd_{i}"] = np.full(t.size, qd)
        cols[f"slow.tau_{'0' if i == 0 else f'ns{i}'}"] = 20 * np.cos(3 * t + i)
    figures = [p.name for p in plot_results(t, cols, folder, {"tau_oj": [242.0, 60.5, 25.3]}, title="browser")]
    anim = write_animation(folder / "animation.gif", t, cols, fps=5, title="browser")
    checks = [{"name": "a pass", "status": "pass", "passed": True, "value": 1.0, "detail": "ok"},
              {"name": "a fail", "status": "fail", "passed": False, "value": 2.0, "detail": "too big"},
              {"name": "a skip", "status": "skipped", "passed": None, "detail": "window not reached"}]
    summary = {"scenario": "browser <check>", "description": "drawn & shown", "completed": True,
               "stop_reason": "reached stop time", "t_end": 1.0, "steps": 1000, "wall_time_s": 0.3,
               "engine": "direct", "overrides": {"experiment.stop_time": 1.0}, "passed": False,
               "checks": checks, "metrics": {"peak_tau_oj": [20.0, 20.0, 20.0], "tau_oj_bound": [242.0, 60.5, 25.3]},
               "plant": None, "coupling": {"algorithm": "jacobi", "order": ["slow", "plant"], "connections": []},
               "animation": anim.record()}
    return write_report(folder, summary, ["results.csv", "summary.json", *figures, "animation.gif"]), figures


@pytest.fixture
def browser(tmp_path):
    require("chromium")
    pytest.importorskip("websocket", reason="websocket-client not installed (the test extra)")
    profile = tmp_path / "profile"
    profile.mkdir()
    b = Browser(profile)
    yield b
    b.close()


@pytest.mark.slow
def test_report_in_chromium(tmp_path, browser):
    folder = tmp_path / "run"
    folder.mkdir()
    page, figures = _run_folder(folder)
    url = page.resolve().as_uri()
    browser.open(url)
    errors = [(m, p) for m, p in browser.events
              if (m == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"))
              or m == "Runtime.exceptionThrown"
              or (m == "Log.entryAdded" and p["entry"].get("level") == "error")]
    assert errors == []
    requests = [p["request"]["url"] for m, p in browser.events if m == "Network.requestWillBeSent"]
    assert requests[0] == url  # the page itself: the network was watched
    assert [u for u in requests[1:] if not u.startswith("data:")] == []
    images = browser.evaluate("Array.from(document.images).map(i => [i.complete, i.naturalWidth, i.naturalHeight])")
    assert len(images) == len(figures) + 1 and all(ok and w > 0 and h > 0 for ok, w, h in images)
    assert images[-1][1:] == [640, 480]  # the animation
    assert browser.evaluate("document.querySelectorAll('#checks tbody tr').length") == 3
    shot = Image.open(io.BytesIO(browser.screenshot())).convert("RGB")
    shot.save(tmp_path / "report.png")  # for whoever looks into a failure
    rect = browser.evaluate("(() => { const r = document.querySelector('#figures img').getBoundingClientRect();"
                            " return [r.left + scrollX, r.top + scrollY, r.width, r.height]; })()")
    x, y, w, h = (int(round(v)) for v in rect)
    assert w > 500 and h > 300
    figure = np.asarray(shot.crop((x, y, x + w, y + h)))
    colours = np.unique(figure.reshape(-1, 3), axis=0)
    inked = np.any(figure < 200, axis=2).mean()
    assert len(colours) > 200 and 0.02 < inked < 0.5, (len(colours), inked)  # drawn, not blank
