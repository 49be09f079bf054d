"""What a calibration workflow is, and how one runs.

A :class:`Workflow` is a protocol-like sequence (prompts, then steps that drive and record,
with the same control, safety and logging as any protocol), an analysis of its log, and the
values it writes into the next revision of the rig file (:mod:`rig.files.revision`). On the
simulated rig, :meth:`Workflow.setup` does to the simulator what the prompts ask an operator to
do (the accelerometer onto a calibrator, the vibrometer's head onto the table).

:func:`calibrate` runs one: plan, run into a log, analyse, check, and (unless told not to, or a
check failed) write the new revision. Nothing is written over the old rig file.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

from drivers.base import STANDARD_GRAVITY


@dataclass
class Options:
    """What the command line gives a workflow (SI units)."""

    spring_stiffness: float | None = None  # N/m; None: the rig file's stiffest spring
    preload_ratio: float = 0.0
    level: float | None = None  # m/s^2; None: the workflow's own
    reference_level: float = STANDARD_GRAVITY  # the calibrator's amplitude, m/s^2
    reference_frequency: float = 159.2  # Hz
    tolerance: float = 0.02  # relative, for the checks against the file's values
    f_low: float = 5.0
    f_high: float = 80.0


@dataclass
class Calibration:
    """What a workflow found."""

    workflow: str
    summary: str  # one line, into the history
    changes: dict[tuple[str, ...], Any] = field(default_factory=dict)
    rows: list[dict] = field(default_factory=list)  # the table for people
    values: dict[str, float] = field(default_factory=dict)  # the figures, SI
    checks: list[tuple[str, bool, str]] = field(default_factory=list)  # (what, ok, detail)
    figure: Any = None

    @property
    def ok(self) -> bool:
        return all(ok for _, ok, _ in self.checks)


class Workflow(ABC):
    name: ClassVar[str]
    #: One line for ``rig calibrate --help``.
    title: ClassVar[str]

    @abstractmethod
    def steps(self, rig, opts: Options) -> str:
        """The protocol's ``steps:`` list, as YAML lines."""

    def setup(self, sim, opts: Options):
        """The simulated rig as the prompts set it up (a :class:`sim.config.SimConfig`)."""
        return sim

    @abstractmethod
    def analyze(self, rec, rig, opts: Options) -> Calibration:
        """The result of a completed log."""

    def limits(self, rig, opts: Options) -> dict[str, str]:
        """The protocol's limits: within the rig's, and low (a calibration drives gently)."""
        lim = rig.limits
        g = STANDARD_GRAVITY
        return {"base_acceleration": f"{min(lim.base_acceleration, g) / g:g} g",
                "drive": f"{min(lim.drive, 1.0):g} V",
                "response_velocity": f"{lim.response_velocity * 1e3:g} mm/s"}


def specimen_spring(rig, opts: Options) -> float:
    if opts.spring_stiffness is not None:
        return opts.spring_stiffness
    return max(rig.springs) if rig.springs else 2370e3


def protocol_text(workflow: Workflow, rig, rig_path: Path, opts: Options) -> str:
    spring = specimen_spring(rig, opts)
    lim = "\n".join(f"  {k}: {v}" for k, v in workflow.limits(rig, opts).items())
    return (f"spec: 1\nname: calibrate-{workflow.name}\n"
            f"description: rig calibrate {workflow.name} ({workflow.title})\n"
            f"rig: {rig_path.resolve()}\nspecimen:\n  spring_stiffness: {spring / 1e3:.6g} kN/m\n"
            f"  preload_ratio: {opts.preload_ratio:g}\nlimits:\n{lim}\nsteps:\n"
            + workflow.steps(rig, opts))


def natural_frequency_hz(motor) -> float:
    """The specimen's small-amplitude natural frequency about its rest state, Hz."""
    a = motor.linear_coefficient
    if motor.is_bistable:  # about a buckled well: twice the (negative) linear term, in size
        return motor.omega0 * math.sqrt(-2.0 * a) / (2 * math.pi)
    return motor.omega0 * math.sqrt(a) / (2 * math.pi)


def calibrate(workflow: Workflow, rig_path: str | Path, *, opts: Options | None = None,
              backend: str = "sim", out: str | None = None, prompter=None, display=None,
              write: bool = True, rig_out: str | None = None):
    """Run ``workflow`` on the rig of ``rig_path``; returns (Calibration, log path, new rig
    file or None). The new revision is written only when the run completed, every check
    passed and ``write`` is true."""
    from analysis.recording import read
    from rig.commands.run import EXIT_CODES
    from rig.errors import IncompleteError, UsageError
    from rig.files.config import load_rig
    from rig.files.protocol import load_protocol
    from rig.files.revision import revision_path, write_revision
    from rig.planning.plan import plan
    from rig.session.assemble import run_protocol

    opts = opts or Options()
    rig_path = Path(rig_path)
    rig, _ = load_rig(rig_path)
    text = protocol_text(workflow, rig, rig_path, opts)
    proto = load_protocol(Path(f"calibrate-{workflow.name}.yaml"), text=text, rig_path=rig_path)
    pl = plan(proto)
    if not pl.ok:
        raise UsageError("the calibration would exceed the rig's limits: " + "; ".join(
            v for s in pl.steps for v in s.violations))
    target = Path(rig_out) if rig_out else revision_path(rig_path, rig.revision + 1)
    if write and target.exists():  # known before anything runs: nothing is run for nothing
        raise UsageError(f"{target} exists: revision {rig.revision + 1} of this rig file was "
                         f"written already (by a calibration before this one); calibrate "
                         f"from it (--rig {target}) or name another file with --rig-out; "
                         "nothing was run")
    res, log = run_protocol(pl, backend_spec=backend, out=out, prompter=prompter,
                            display=display, setup=lambda sim: workflow.setup(sim, opts))
    if res.outcome != "completed":
        raise IncompleteError(f"the calibration run did not complete ({res.outcome}: "
                              f"{res.reason}); nothing was written (log: {log})",
                              status=EXIT_CODES.get(res.outcome, 3))
    cal = workflow.analyze(read(log), rig, opts)
    new = None
    if write and cal.ok:  # a check's result is kept in the history even with no change
        try:
            new = write_revision(rig_path, cal.changes, workflow=workflow.name,
                                 result=cal.summary, log=str(log), out=rig_out)
        except FileExistsError as exc:  # written meanwhile, by another calibration
            raise IncompleteError(f"{exc.filename} was written while this calibration ran: "
                                  f"it is left as it is; this calibration's result is in "
                                  f"its log {log}") from None
    return cal, log, new
