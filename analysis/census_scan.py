"""The brute-force scan alone (``rig predict --census``): attractors of eq 4.10 at given
levels or frequencies, from a grid of starts denser and wider than the one the continuation
seeds its branches from, integrated twice as long.

The diagram's own censuses (:mod:`analysis.diagram_starts`) start branches from what they
reach, so what they find is on the diagram by construction. This scan is the check of that:
its starts (:data:`GRID` values of displacement and of velocity, staggered against the
diagram's grid and reaching half as far again) and its length (:data:`PERIODS` periods) are
its own, and it runs at every value asked, not at a few of them. A periodic attractor it
reaches that matches no stable orbit of the diagram (after its section points are shot to an
exact fixed point: :func:`analysis.census_report.report`) is a miss of the continuation.

Each value is one task, :func:`scan_one`, a pure function of plain numbers: it runs in this
process or on a Dask worker alike.
"""

from __future__ import annotations

import numpy as np

from analysis.attractors import Census, census, start_reach, well_bottom
from analysis.theory import Model
from sim.motor import MotorParams

#: Values of displacement and of velocity in the scan's grid (GRID**2 + 2 starts: the grid,
#: the rest state and the bottom of the other well).
GRID = 12
#: The scan's starts reach this much further than the diagram's grid.
WIDER = 1.5
#: Periods integrated from each start.
PERIODS = 600


def scan_starts(model, z: float, omega: float, grid: int = GRID) -> np.ndarray:
    """A grid of ``grid`` x ``grid`` starts, its cells' centres, over ``WIDER`` times the
    diagram's reach, and both well bottoms (or the rest state)."""
    reach = WIDER * start_reach(model, z, omega)
    speed = reach * max(omega, 1e-3)
    edges = np.linspace(-1.0, 1.0, grid + 1)
    centres = 0.5 * (edges[1:] + edges[:-1])
    wells = well_bottom(model)
    pts = [(x * reach, y * speed) for x in centres for y in centres]
    return np.array(pts + [(wells, 0.0), (-wells, 0.0)])


def scan_one(motor: MotorParams, parameter: str, value: float, fixed: float,
             grid: int = GRID, periods: int = PERIODS) -> Census:
    """The attractors at one value: a level (N) at frequency ``fixed`` (Hz) for
    ``parameter="excitation"``, or a frequency (Hz) at level ``fixed`` (N)."""
    model = Model.of(motor)
    if parameter == "excitation":
        p, z, omega = motor.z_from_force(value), -motor.z_from_force(value), \
            motor.omega_from_hz(fixed)
    else:
        p, z, omega = motor.omega_from_hz(value), -motor.z_from_force(fixed), \
            motor.omega_from_hz(value)
    return census(model, z, omega, p, starts=scan_starts(model, z, omega, grid),
                  periods=periods)
