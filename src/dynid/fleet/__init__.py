"""Fleet identification on Dask: many robots and days in one call; Monte Carlo on the same engine.

- :func:`run_fleet` (:mod:`dynid.fleet.run`): every row of a manifest
  (:mod:`dynid.fleet.manifest`) identified on a Dask cluster (:mod:`dynid.fleet.cluster`: local
  worker processes by default, or any scheduler), resumable; the results table
  (:mod:`dynid.fleet.tables`), the drift of every robot's joint terms over time
  (:mod:`dynid.fleet.drift`) and a figure per robot (:mod:`dynid.fleet.plots`).
- :func:`run_montecarlo` (:mod:`dynid.fleet.montecarlo`): N noise draws of a case identified
  with each method, and the error distributions: the paper's arm4 (:mod:`dynid.fleet.paper_case`)
  or any robot judged on a held-out motion (:mod:`dynid.fleet.robot_case`); a draw's row and the
  case interface in :mod:`dynid.fleet.draws`.

Dask, pandas and matplotlib are imported only when work starts (``pip install "dynid[fleet]"``).
"""

from dynid.fleet.draws import DrawRow, MethodSummary, MonteCarloCase
from dynid.fleet.drift import Drift, detect_drift
from dynid.fleet.item import ItemRecord, identify_item
from dynid.fleet.manifest import FleetItem, ItemOptions, Manifest, read_manifest
from dynid.fleet.montecarlo import MonteCarloResult, run_montecarlo
from dynid.fleet.paper_case import PaperCase
from dynid.fleet.robot_case import RobotCase
from dynid.fleet.run import FleetResult, run_fleet

__all__ = [
    "DrawRow",
    "Drift",
    "FleetItem",
    "FleetResult",
    "ItemOptions",
    "ItemRecord",
    "Manifest",
    "MethodSummary",
    "MonteCarloCase",
    "MonteCarloResult",
    "PaperCase",
    "RobotCase",
    "detect_drift",
    "identify_item",
    "read_manifest",
    "run_fleet",
    "run_montecarlo",
]
