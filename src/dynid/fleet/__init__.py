"""Fleet identification on Dask: many robots and days in one call; Monte Carlo on the same engine.

- :func:`run_fleet` (:mod:`dynid.fleet.run`): every row of a manifest
  (:mod:`dynid.fleet.manifest`) identified on a Dask cluster (:mod:`dynid.fleet.cluster`: local
  worker processes by default, or any scheduler), resumable; the results table
  (:mod:`dynid.fleet.tables`), the drift of every robot's joint terms over time
  (:mod:`dynid.fleet.drift`) and a figure per robot (:mod:`dynid.fleet.plots`).
- :func:`run_montecarlo` (:mod:`dynid.fleet.montecarlo`): N noise draws of the paper's arm4
  case identified with each method; the error distributions.

Dask, pandas and matplotlib are imported only when work starts (``pip install "dynid[fleet]"``).
"""

from dynid.fleet.drift import Drift, detect_drift
from dynid.fleet.item import ItemRecord, identify_item
from dynid.fleet.manifest import FleetItem, ItemOptions, Manifest, read_manifest
from dynid.fleet.montecarlo import MonteCarloResult, run_montecarlo
from dynid.fleet.run import FleetResult, run_fleet

__all__ = [
    "Drift",
    "FleetItem",
    "FleetResult",
    "ItemOptions",
    "ItemRecord",
    "Manifest",
    "MonteCarloResult",
    "detect_drift",
    "identify_item",
    "read_manifest",
    "run_fleet",
    "run_montecarlo",
]
