"""Sweeps and Monte Carlo studies on Dask: many runs of one scenario.

A sweep file (TOML, docs/studies.md) names a scenario, the overrides every run shares
([set]), what varies ([parameters]: lists, or normal / uniform / loguniform distributions; a key
without a dot is a sweep variable that [derived] expressions turn into scenario keys), the design
([design]: grid, random, latin-hypercube, sobol, with samples and seed), how a run is classified
([classify]) and the checks over the whole sweep ([[checks]]).

Rooms: :mod:`.load` (the file, validated against the scenario), :mod:`.designs` (the points),
:mod:`.table` (runs.csv), :mod:`.checks` (outcomes and sweep checks), :mod:`.worker` (what a Dask
worker runs, its warm-up), :mod:`.cluster` (the client), :mod:`.run` (:func:`run_sweep`). The
plots are in :mod:`flexrobot.visuals.sweep_plots`.

The public API is imported from here; names load on first use, so that validating a sweep file
imports neither Dask nor pandas.
"""

from ..contract.lazy import lazy_exports

_EXPORTS = {
    "run": ("run_sweep", "plan"),
    "load": ("load_sweep", "shipped_sweeps"),
    "spec": ("Sweep", "Parameter", "Classify", "SweepCheck"),
    "designs": ("points",),
    "cluster": ("dask_client",),
}
__getattr__, __dir__, __all__ = lazy_exports(__name__, {**_EXPORTS, "..contract": ("ScenarioError",)})
