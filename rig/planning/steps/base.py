"""What a step type is: one class that owns everything about one kind of step.

A :class:`StepType` has a ``name`` (its key in protocol files) and a ``model`` (its schema:
a :class:`rig.files.schema.Model` with people's units), and says

- :meth:`~StepType.segments`: what the engine does, as segments (``check``, ``control``,
  ``free``, ``open``, ``prompt``; see :mod:`rig.planning.plan`);
- :meth:`~StepType.levels`, :meth:`~StepType.frequencies`: its expected excitation levels
  (modal force, N) and drive frequencies, from which the planner checks the limits and
  predicts the response;
- :meth:`~StepType.summary`: its line in ``rig check`` and the log;
- :meth:`~StepType.analyze` and :meth:`~StepType.plot`: what ``rig analyze`` makes of its data.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from rig.files.schema import Model, validate
from rig.files.yamlfile import Document
from rig.planning.plan import PlanContext, Segment
from rig.run.programs import Envelope


@dataclass
class RecordedSegment:
    """One recorded segment's inputs, by role, from a log (SI units).

    The samples are read from ``source`` (:class:`rig.offline.segment_source.SegmentSource`)
    when first asked for, and then kept: ``t``, ``acceleration``, ``velocity``,
    ``displacement``, ``channels`` and ``drive`` load the whole segment; :meth:`pieces`
    reads it a range of columns at a time (what an analysis that must not hold a long
    segment uses)."""

    label: str
    kind: str  # control | free | open
    frequency_hz: float
    envelope: Envelope
    drive_index: int  # where its drive began
    first_index: int  # input sample index of the first column
    columns: int  # its samples
    t_span: tuple[float, float]  # s from the run's start: its first and its last column's
    source: Any  # reads its columns
    cut: bool  # the run ended before the segment did
    sweep: Any = None  # analysis.chirp.SweepLaw of a swept segment
    program: dict = field(default_factory=dict)  # the drive program's fields, as logged
    #: each channel's (role, SI unit), by name
    channel_info: dict[str, tuple[str, str]] = field(default_factory=dict)

    #: the operator's holds ``(drive index, samples)`` and level steps ``(drive index, dB,
    #: ramp samples)`` in it (rig.run.operator_requests), as the log's reader found them
    holds: tuple = ()
    levels: tuple = ()

    @cached_property
    def _whole(self) -> dict[str, np.ndarray]:
        return self.source.read(0, self.columns, drive=self.sweep is not None)

    @property
    def t(self) -> np.ndarray:
        """s from the run's start, per column."""
        return self._whole["t"]

    @property
    def acceleration(self) -> np.ndarray:
        return self._whole["acceleration"]

    @property
    def velocity(self) -> np.ndarray:
        return self._whole["velocity"]

    @property
    def displacement(self) -> np.ndarray:
        return self._whole["displacement"]

    @property
    def channels(self) -> dict[str, np.ndarray]:
        """Every channel the rig file lists, by name (the three above among them), SI."""
        return self._whole["channels"]

    @property
    def drive(self) -> np.ndarray | None:
        """V, the drive sample each column answers (index - latency); swept segments only."""
        return self._whole.get("drive")

    def pieces(self, c0: int, c1: int) -> dict[str, np.ndarray]:
        """Columns [c0, c1) of the segment (``t`` and the three roles), read afresh."""
        return self.source.read(c0, c1)

    def further(self) -> list[str]:
        """The channels beyond the paper's three (a force gauge, a second accelerometer)."""
        known = ("base_acceleration", "beam_velocity", "beam_displacement")
        return [n for n, (role, _) in self.channel_info.items() if role not in known]

    def target(self, latency: int, rate: float, t: np.ndarray | None = None) -> np.ndarray:
        """The target at each column's drive time (inputs lag by the latency): the envelope at
        the schedule's time (which stood still while the operator held it), times the
        operator's level offset. ``t``: at these times (s from the run's start) instead of
        every column's."""
        t = self.t if t is None else t
        if not self.holds and not self.levels:
            return self.envelope(t - (latency + self.drive_index) / rate)
        from rig.run.operator_requests import offset_db

        drive = np.rint(t * rate) - latency  # the drive index each column answers
        played = drive - self.drive_index
        for at, n in self.holds:
            played -= np.clip(drive - at, 0, n)
        target = self.envelope(played / rate)
        return target * 10.0 ** (offset_db(drive, self.levels) / 20.0) if self.levels else target


@dataclass
class StepData:
    """A step's data as ``rig analyze`` hands it to its step type."""

    index: int
    kind: str
    summary: str
    frequency_hz: float
    segments: list[RecordedSegment]
    rate: float
    latency: int
    frame: str
    ac_coupling_hz: float
    rest_displacement: float
    participation: float
    motor: Any  # callable -> sim.motor.MotorParams of the logged specimen
    options: dict = field(default_factory=dict)  # the analysis' settings (rig analyze options)
    log: str = ""  # the log's file name without .mcap: the figures are named after it
    control: list = field(default_factory=list)  # the step's /control records
    bounds: Any = None  # the run's validity bounds (rig.planning.steps.validity.Bounds)
    response_limit: float | None = None  # the protocol's response velocity limit, m/s
    run_date: str = ""  # the run's wall-clock start, UTC, for the figures' titles


@dataclass
class StepResult:
    index: int
    kind: str
    summary: str
    frequency_hz: float = 0.0
    windows: list[dict] = field(default_factory=list)
    results: list[dict] = field(default_factory=list)
    jumps: list[dict] = field(default_factory=list)
    aperiodic: list[dict] = field(default_factory=list)
    curve: Any = None  # analysis.sweep.SweepCurve for sweeps
    series: dict | None = None
    note: str = ""
    data: Any = None  # the StepData it was made from (for its plot)
    theory: Any = None  # the exact diagram behind it, when the specimen is known
    extra: dict = field(default_factory=dict)  # further results, as they go into the report

    def as_dict(self) -> dict:
        # "step" counts from 1, as the text, the result tables and the catalog do
        d = {"step": self.index + 1, "kind": self.kind, "summary": self.summary,
             "frequency_hz": self.frequency_hz}
        if self.windows or self.kind == "level_sweep":
            d["windows"] = self.windows
            d["jumps"] = self.jumps
            d["aperiodic"] = self.aperiodic
            d["amplitude"] = "fundamental-harmonic velocity amplitude, beam relative to supports"
        if self.results:
            d["results"] = self.results
        d.update(self.extra)
        if self.note:
            d["note"] = self.note
        return d


class StepType(ABC):
    """Base of every step type; subclasses set ``name`` and ``model`` and plan their segments."""

    name: ClassVar[str]
    model: ClassVar[type[Model]]
    #: The step's body is a line of text, not a mapping (``- prompt: ...``).
    body_is_text: ClassVar[bool] = False

    def parse(self, body: Any, doc: Document, loc: tuple) -> Model:
        """Validate the step's body (the value under its key) into ``model``."""
        return validate(self.model, doc, body, prefix=loc)

    @abstractmethod
    def segments(self, step: Model, ctx: PlanContext) -> list[Segment]:
        """What the engine does for this step, in order."""

    def frequencies(self, step: Model) -> tuple[float, ...]:
        f = getattr(step, "frequency", 0.0)
        return (f,) if f > 0 else ()

    def levels(self, step: Model, ctx: PlanContext) -> tuple[float, float]:
        """Least and greatest modal force (N) the step excites."""
        level = getattr(step, "excitation", None)
        if level is None:
            return 0.0, 0.0
        f = ctx.motor.modal_force(ctx.acceleration(level))
        return f, f

    #: whether the step can hold branches unstable at a fixed frequency (the phase-locked
    #: ones): its expected response is then every one-term branch's, not only the stable ones'
    holds_every_branch: ClassVar[bool] = False

    def predicts_response(self) -> bool:
        """Whether the planner predicts the step's response (checked against the limit)."""
        return True

    def problems(self, step: Model, ctx: PlanContext) -> list[str]:
        """What makes this step impossible on this rig, beyond the limits (none by default)."""
        return []

    def summary(self, step: Model, lo: float, hi: float) -> str:
        fs = ", ".join(f"{f:g}" for f in self.frequencies(step))
        return f"{fs} Hz at {hi * 1e3:.3g} mN"

    def analyze(self, data: StepData) -> StepResult:
        return StepResult(data.index, data.kind, data.summary, data.frequency_hz)

    def figure(self, result: StepResult, data: StepData):
        """The step's figure (a matplotlib Figure), or None when it draws none."""
        return None

    def plot(self, result: StepResult, data: StepData, folder: Path) -> list[Path]:
        """Write :meth:`figure`, and for a sine step its control plot, into ``folder``;
        returns the files written."""
        from analysis.plots import save

        # named after the log: the figures of two logs in one folder never overwrite each other
        name = f"{data.log}-" if data.log else ""
        name += f"step{result.index + 1:02d}-{result.kind}"
        out = []
        for fig, suffix in ((self.figure(result, data), ""),
                            (control_plot(result, data), "-control")):
            if fig is not None:
                stamp(fig, data)
                out.append(save(fig, Path(folder) / f"{name}{suffix}.png"))
        return out


def control_plot(result: StepResult, data: StepData):
    """The control plot of a sine step (analysis.control_figure), or None."""
    if not data.control or data.bounds is None:
        return None
    import numpy as np

    from analysis.control_figure import control_figure
    from rig.planning.steps.validity import causes, validity_suffix

    b = data.bounds
    invalid = np.array([bool(causes(r, b)) for r in data.control
                        if (r.get("frequency_hz") or 0) > 0])
    return control_figure(data.control, alarm_db=b.alarm_band_db, abort_db=b.abort_band_db,
                          drive_limit=b.drive_v, invalid=invalid,
                          title=f"step {result.index + 1}: {result.kind}: {result.summary}: "
                                "control, measured against target" + validity_suffix(result))


def stamp(fig, data: StepData) -> None:
    """The log's name and the run's date under a figure's title: a figure on its own still
    says which run it is of."""
    if not data.log:
        return
    line = f"{data.log}.mcap, {data.run_date}" if data.run_date else f"{data.log}.mcap"
    title = fig._suptitle
    if title is not None:
        title.set_text(f"{title.get_text()}\n{line}")
    elif fig.axes:
        ax = fig.axes[0]
        ax.set_title(f"{ax.get_title()}\n{line}" if ax.get_title() else line, fontsize=9)
    fig.tight_layout()
