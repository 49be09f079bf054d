"""``rig calibrate``: the workflows that commission a rig, each a protocol-like sequence run
on the rig, analysed, checked, and written into the next revision of the rig file.

- ``latency`` (:mod:`rig.workflows.calibration.latency`): the AO-to-AI delay;
- ``accelerometer`` (:mod:`rig.workflows.calibration.accelerometer`): the sensitivity against a
  handheld calibrator;
- ``shaker`` (:mod:`rig.workflows.calibration.shaker`): the drive-to-acceleration transfer function
with
  the specimen mounted, the controller's prior from then on;
- ``vibrometer`` (:mod:`rig.workflows.calibration.vibrometer`): its velocity against the integrated
  accelerometer, the head on the table;
- ``mode`` (:mod:`rig.workflows.calibration.mode`): the specimen's natural frequency and damping
  ratio by a ring-down, for the phase-locked steps' gains.

See :mod:`rig.workflows.calibration.base` for how one runs.
"""

from __future__ import annotations

from rig.workflows.calibration.accelerometer import Accelerometer
from rig.workflows.calibration.base import Calibration, Options, Workflow, calibrate
from rig.workflows.calibration.latency import Latency
from rig.workflows.calibration.mode import Mode
from rig.workflows.calibration.shaker import Shaker
from rig.workflows.calibration.vibrometer import Vibrometer

WORKFLOWS: dict[str, Workflow] = {w.name: w for w in (Latency(), Accelerometer(), Shaker(),
                                                       Vibrometer(), Mode())}

__all__ = ["WORKFLOWS", "Calibration", "Options", "Workflow", "calibrate"]
