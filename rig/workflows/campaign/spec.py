"""Campaign files: what a campaign runs, validated like every file (``file:line: key``).

    spec: 1
    name: fig5-16hz
    kind: runs                      # runs | predictions | basins
    backend: sim
    log: full                       # full | summary: no samples, for parameter studies
    protocols: [../protocols/sweep-16hz-*.yaml]      # paths or globs, from this file's folder
    # or a grid over a template protocol:
    grid:
      template: ../protocols/dwell-fig3-26hz-k42.1kN-p0.95.yaml
      springs: [42.1 kN/m, 99.8 kN/m]
      preloads: [0.75, 0.95]
      frequencies: [16 Hz, 26 Hz]   # every step that has a frequency gets each
      levels: [10 mN, 20 mN]        # every step that has one excitation gets each

A ``predictions`` campaign gives ``grid`` (springs, preloads, frequencies) and ``levels``; each
task is the exact diagram of one specimen at one frequency, read at each level. A ``basins``
campaign gives one specimen and drive and a grid of initial states::

    basins: {spring: 42.1 kN/m, preload: 0.95, frequency: 16 Hz, excitation: 20 mN,
             displacement: "-3 mm:3 mm:10", velocity: "-400 mm/s:400 mm/s:10", periods: 60}
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field, model_validator

from rig.files.schema import Count, Frequency, Level, Model, Name, Q
from rig.files.yamlfile import Document, FileError, load

#: The most tasks a campaign file may ask for, and the most results they may hold, checked
#: before anything is built: a grid of 10^10 runs, a predictions grid of 10^8 readings or a
#: basin map of 10^8 states is refused with its file, line and key.
MAX_TASKS = 10_000
MAX_PREDICTIONS = 200_000  # diagrams x levels
MAX_BASIN_STATES = 250_000
MAX_PROTOCOL_FILES = 10_000

Stiffness = Q("stiffness", unit="kN/m", gt=0)
Preload = Q("dimensionless", ge=0, le=3)


class Grid(Model):
    template: str | None = None
    springs: list[Stiffness] = Field(default_factory=list, max_length=100)
    preloads: list[Preload] = Field(default_factory=list, max_length=100)
    frequencies: list[Frequency] = Field(default_factory=list, max_length=1000)
    levels: list[Level] = Field(default_factory=list, max_length=1000)


class Basins(Model):
    spring: Stiffness
    preload: Preload
    frequency: Frequency
    excitation: Level
    displacement: str = "-3 mm:3 mm:10"  # FROM:TO:COUNT, relative to the flat beam
    velocity: str = "-400 mm/s:400 mm/s:10"
    periods: Count = Field(60, ge=10, le=10000)
    rows_per_task: Count = Field(10, ge=1, le=10000)


class CampaignFile(Model):
    spec: Literal[1]
    name: Name = Field(min_length=1, max_length=120)
    description: str = ""
    kind: Literal["runs", "predictions", "basins"] = "runs"
    rig: str | None = None  # predictions and basins: the rig file (default: the paper's)
    backend: str = "sim"
    #: a run's log: ``full`` (every sample), or ``summary``: the control, response and event
    #: records without /raw, /drive and /signals (a tenth of the size; its rows are the live
    #: response windows, and ``rig analyze`` has no samples to read in it)
    log: Literal["full", "summary"] = "full"
    protocols: list[str] = Field(default_factory=list, max_length=10000)
    grid: Grid | None = None
    basins: Basins | None = None

    @model_validator(mode="after")
    def _what(self):
        if self.kind == "runs":
            if bool(self.protocols) == (self.grid is not None):
                raise ValueError("a runs campaign names its protocols or a grid over a "
                                 "template (exactly one)")
            if self.grid is not None and not self.grid.template:
                raise ValueError("grid.template: the protocol the grid varies is missing")
        if self.kind == "predictions":
            g = self.grid
            if g is None or not (g.springs and g.preloads and g.frequencies and g.levels):
                raise ValueError("a predictions campaign needs grid.springs, preloads, "
                                 "frequencies and levels")
        if self.kind == "basins" and self.basins is None:
            raise ValueError("a basins campaign needs its basins: section")
        if self.grid is not None:
            g = self.grid
            if self.kind == "predictions":
                n = len(g.springs) * len(g.preloads) * len(g.frequencies)
                if n > MAX_TASKS:
                    raise ValueError(f"grid: {n} diagrams (springs x preloads x frequencies) "
                                     f"is more than {MAX_TASKS}: refused")
                if n * len(g.levels) > MAX_PREDICTIONS:
                    raise ValueError(f"grid: {n} diagrams x {len(g.levels)} levels is more "
                                     f"than {MAX_PREDICTIONS} readings: refused")
            else:
                n = 1
                for values in (g.springs, g.preloads, g.frequencies, g.levels):
                    n *= max(len(values), 1)
                if n > MAX_TASKS:
                    raise ValueError(f"grid: {n} runs (springs x preloads x frequencies x "
                                     f"levels) is more than {MAX_TASKS}: refused")
        return self


def load_campaign(path: str | Path) -> tuple[CampaignFile, Document]:
    from rig.files.config import check_spec
    from rig.files.schema import validate

    doc = load(path)
    if not isinstance(doc.data, dict):
        raise FileError(doc.path, [(1, "", "a campaign file is a mapping of keys")])
    check_spec(doc)
    return validate(CampaignFile, doc), doc
