"""Physics: trains, run parameters and variants, :func:`simulate`, sweeps.

* :mod:`~tcoaster.physics.simulation` -- ``Car`` / ``Train`` / ``SimParams`` / ``Variants``,
  :func:`simulate` and its :class:`Results` (the kernels are :mod:`tcoaster.kernels.physics`);
* :mod:`~tcoaster.physics.prep` -- the compact per-track tables the step reads;
* :mod:`~tcoaster.physics.sweep` -- grids, Latin hypercubes, result tables, heatmaps;
* :mod:`~tcoaster.physics.reference` -- the NumPy twin and the pure-Python loop: oracles of the
  tests and baselines of the benchmarks, not the product.
"""
from __future__ import annotations

from .simulation import (END_STATES, FRICTION_MODELS, G_METHODS, INTEGRATORS, MAX_CARS,
                         SUMMARY_KEYS, TRACE_COLUMNS, TRACE_G, TRACE_STATES, VARIANT_FIELDS,
                         Car, Results, SimParams, Train, Variants, simulate)

__all__ = ["END_STATES", "FRICTION_MODELS", "G_METHODS", "INTEGRATORS", "MAX_CARS",
           "SUMMARY_KEYS", "TRACE_COLUMNS", "TRACE_STATES", "TRACE_G", "VARIANT_FIELDS", "Car",
           "Results", "SimParams", "Train", "Variants", "simulate"]
