"""The figures the README and docs/reproduction.md give for the paper's claims, measured from the
shipped scenarios (run by hand after a change that moves them; about ten seconds):

    python bench/claims.py            # measure, write docs/claims.json, update both pages
    python bench/claims.py --check    # measure and compare with docs/claims.json (exit 1 if they differ)

Each figure names its scenario (and overrides), the statistic and the window it is taken over;
docs/claims.json keeps them, and each page shows a figure between ``<!-- claim:ID -->`` and
``<!-- /claim -->``: one source, so the pages cannot disagree (tests/test_docs.py checks them).
Runs use the direct engine, which gives the FMUs' numbers to 1e-12, with the samples the
scenarios record (every 10 ms): peaks are peaks of those samples.
"""

import argparse
import json
import re
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CLAIMS = ROOT / "docs" / "claims.json"
PAGES = (ROOT / "README.md", ROOT / "docs" / "reproduction.md")
MARK = re.compile(r"<!-- claim:([\w-]+) -->(.*?)<!-- /claim -->", re.S)


def _g(x, digits=2) -> str:
    """x to ``digits`` significant digits, an exponent written short (8.3e3, 4e-05 -> 4e-5)."""
    text = f"{x:.{digits}g}"
    if "e" in text:
        mantissa, exponent = text.split("e")
        text = f"{mantissa}e{int(exponent)}"
    return text


def _axes(values, unit="rad") -> str:
    return " / ".join(_g(v) for v in values) + (f" {unit}" if unit else "")


def _range(values, unit="x") -> str:
    lo, hi = min(values), max(values)
    return f"{_g(lo)}{unit}" if _g(lo) == _g(hi) else f"{_g(lo)}-{_g(hi)}{unit}"


class Runs:
    """Each scenario (with overrides) run once, its recorded columns by name."""

    def __init__(self, tmp: Path):
        self.tmp, self.cache = tmp, {}

    def __call__(self, scenario: str, overrides: dict | None = None):
        from flexrobot.robot import run_scenario

        key = (scenario, json.dumps(overrides or {}, sort_keys=True))
        if key not in self.cache:
            out = self.tmp / f"run{len(self.cache)}"
            summary = run_scenario(scenario, overrides, engine="direct", out_dir=out, plots=False)
            table = np.loadtxt(out / "results.csv", delimiter=",", skiprows=1, ndmin=2)
            header = (out / "results.csv").read_text().splitlines()[0].split(",")
            cols = {c: table[:, i] for i, c in enumerate(header)}
            for i in range(3):
                cols[f"e_{i}"] = cols[f"slow.qd_{i}"] - cols[f"plant.q_{i}"]
            self.cache[key] = (summary, cols)
        return self.cache[key]


def _window(cols, t0, t1):
    t = cols["time"]
    return (t >= t0 - 1e-9) & (t <= t1 + 1e-9)


def _rms(x):
    return float(np.sqrt(np.mean(x ** 2)))


def measure(runs: Runs) -> dict:
    """id -> {"scenario", "what", "value", "text"}: every figure, measured."""
    out = {}

    def add(key, scenario, what, value, text):
        out[key] = {"scenario": scenario, "what": what, "value": value, "text": text}

    _, c = runs("paper-ilrci")
    w = _window(c, 15, 20)
    value = [float(np.abs(c[f"e_{i}"][w]).max()) for i in range(3)]
    add("tracking", "paper-ilrci", "max abs(q_d - q) over [15, 20] s, per axis", value, _axes(value))

    s, _ = runs("paper-ilrci-10ms")
    add("step-10ms", "paper-ilrci-10ms", "the time the 10 ms run stops at (non-finite torques)", s["t_end"],
        f"{s['t_end']:.2g} s")

    _, rc = runs("periodic")
    _, no = runs("periodic-no-rc")
    w = _window(rc, 35, 40)
    ratio = [_rms(no[f"e_{i}"][w]) / _rms(rc[f"e_{i}"][w]) for i in range(3)]
    add("rc-periodic", "periodic vs periodic-no-rc", "RMS(q_d - q) over the last period [35, 40] s, "
        "without RC / with RC, per axis", ratio, _range(ratio))

    s_rc, _ = runs("paper-ilrci")
    s_no, _ = runs("ablation-no-rc")
    ratio = [a / b for a, b in zip(s_rc["metrics"]["final_error"], s_no["metrics"]["final_error"])]
    add("rc-constant", "paper-ilrci vs ablation-no-rc", "final abs(q_d - q) at 20 s, with RC / without, "
        "per axis (the smallest ratio)", ratio, f"{_g(min(ratio))}x or more")

    _, c = runs("ablation-no-fast")
    beyond = np.flatnonzero(np.abs(c["e_2"]) > 3.0)
    t = float(c["time"][beyond[0]]) if beyond.size else float("nan")
    add("no-fast", "ablation-no-fast", "the first time abs(q_d,2 - q_2) exceeds 3 rad without tau_nf", t,
        f"{t:.2g} s")

    _, vf = runs("paper-ilrci")
    _, nvf = runs("ablation-no-virtual-force")
    w = _window(vf, 3, 20)
    value = [_rms(vf["plant.delta_11"][w]), _rms(nvf["plant.delta_11"][w])]
    add("vf-link", "paper-ilrci vs ablation-no-virtual-force", "RMS delta_11 over [3, 20] s, with and "
        "without the virtual force", value, f"{_g(value[0])} vs {_g(value[1])} m")

    _, c = runs("ablation-no-compensation")
    w = _window(c, 19, 20)
    value = [float(np.abs(c[f"e_{i}"][w]).max()) for i in range(3)]
    add("no-compensation", "ablation-no-compensation", "max abs(q_d - q) over [19, 20] s without the "
        "compensation (the limit cycle), per axis", value, _axes(value))

    s, c = runs("paper-ilrci")
    w = _window(c, 10, 20)
    peak = float(np.abs(c["fast.tau_m1"][w]).max())
    add("tau-m-chatter", "paper-ilrci", "max abs(tau_m1) over [10, 20] s (literal sgn)", peak, f"{peak:.2g} N.m")
    bound = s["metrics"]["tau_oj_bound"]
    add("eq49-bound", "paper-ilrci", "k0 + k1 + k2 + gamma of eq. 49, per axis", bound,
        " / ".join(_g(b, 3) for b in bound) + " N.m")

    _, c = runs("ours")
    w = _window(c, 10, 20)
    peak = float(np.abs(c["fast.tau_m1"][w]).max())
    add("tau-m-ours", "ours", "max abs(tau_m1) over [10, 20] s (boundary layer 0.05)", peak, f"{peak:.2g} N.m")

    s, _ = runs("ours-10ms")
    value = s["metrics"]["final_error"]
    add("ours-10ms", "ours-10ms", "final abs(q_d - q) at 20 s, 10 ms step, per axis", value, _axes(value))

    gs, _ = runs("paper-ilrci")
    jac, _ = runs("paper-ilrci", {"experiment.algorithm": "jacobi"})
    value = [jac["metrics"]["final_error"], gs["metrics"]["final_error"]]
    add("jacobi", "paper-ilrci under jacobi vs gauss-seidel", "final abs(q_d - q) at 20 s under Jacobi "
        "(controllers told the delay) and under Gauss-Seidel, per axis", value,
        f"{_axes(value[0], '')} rad against {_axes(value[1])}")
    return out


def render(page: Path, claims: dict) -> str:
    """The page with every marked figure replaced by its text."""
    def text(m):
        return f"<!-- claim:{m.group(1)} -->{claims[m.group(1)]['text']}<!-- /claim -->"
    return MARK.sub(text, page.read_text())


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--check", action="store_true", help="compare with docs/claims.json; write nothing")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        claims = measure(Runs(Path(tmp)))
    if args.check:
        old = json.loads(CLAIMS.read_text())
        changed = [k for k in claims if old.get(k, {}).get("text") != claims[k]["text"]]
        for k in changed:
            print(f"{k}: {old.get(k, {}).get('text')} -> {claims[k]['text']}")
        print(f"{len(claims) - len(changed)} of {len(claims)} figures as in docs/claims.json")
        sys.exit(1 if changed else 0)
    CLAIMS.write_text(json.dumps(claims, indent=2) + "\n")
    for page in PAGES:
        page.write_text(render(page, claims))
    for key, c in claims.items():
        print(f"{key:16s} {c['text']:40s} {c['scenario']}: {c['what']}")


if __name__ == "__main__":
    main()
