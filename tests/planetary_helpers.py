"""Shared planetary-stage set-ups for the stage tests (and validation/planetary_checks.py)."""
from __future__ import annotations

import exudyn as exu
import numpy as np
from exudyn.itemInterface import LoadCoordinate, MarkerNodeCoordinate

from exudyn_bevel.multibody import model as mdl
from exudyn_bevel.multibody.planetary import (PlanetaryStageItems, PlanetaryStageParameters,
                                              add_planetary_stage)


def sun_torque_static(params: PlanetaryStageParameters, torque: float
                      ) -> tuple[exu.SystemContainer, exu.MainSystem, PlanetaryStageItems,
                                 np.ndarray]:
    """The stage with a torque (N m) on the sun spin, solved statically: (sc, mbs, items, q).
    The meshes' residual is evaluated once at q, so every mesh's ``monitor[0]`` holds its
    lambda at the solution (the carrier may have turned: the gradient at carrier angle 0
    would not apply)."""
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    items = add_planetary_stage(mbs, params)
    m = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=items.nodes["sun"], coordinate=2))
    mbs.AddLoad(LoadCoordinate(markerNumber=m, load=torque))
    mbs.Assemble()
    ss = exu.SimulationSettings()
    ss.staticSolver.verboseMode = 0
    ss.solution.file.write = False
    ss.solution.sensors.active = False
    assert mbs.SolveStatic(ss)
    q = mbs.systemData.GetODE2Coordinates()
    mdl.ode2_mass_and_residual(mbs, q, np.zeros_like(q), 0.0)
    return sc, mbs, items, q


def central_gradient(energy, q: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """dV/dq by central differences, step ``steps[j]`` in coordinate j (an independent check
    of a generalised force: Q = -dV/dq)."""
    grad = np.zeros(q.size)
    for j, h in enumerate(steps):
        e = np.zeros(q.size)
        e[j] = h
        grad[j] = (energy(q + e) - energy(q - e)) / (2 * h)
    return grad
