"""The runs behind the report: the shipped protocols of Figs 3-5 and 7 as one campaign.

``quick`` (for tests and a first look) shortens every run: the level sweeps' triangle at
0.05 Hz instead of 0.003 Hz (20 s instead of 333 s: the sweep is then 17 times faster than
the paper's, and its jumps lag further behind the folds), the dwells' settle and record at 1 s.
The report says so on its first line.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from rig.files.yamlfile import read_text_file
from rig.workflows.campaign.build import run_task
from rig.workflows.campaign.tasks import Task

ROOT = Path(__file__).resolve().parents[3]
#: The four springs of the paper (kN/m) and their stiffness ratios kappa (Table 1, Fig 5).
SPRINGS = (("2370", 0.3), ("337", 0.0426), ("99.8", 0.0126), ("42.1", 0.0053))
PRELOADS = ("0.75", "0.95", "1.10")


@dataclass(frozen=True)
class Run:
    figure: str  # "3", "4", "5", "7"
    spring_kn_m: float
    preload: float
    frequency_hz: float
    task: Task


def protocol_folder() -> Path:
    """The shipped protocols: the checkout's, else the installed package's copies."""
    return ROOT / "protocols"


def paper_runs(*, quick: bool = False) -> list[Run]:
    folder = protocol_folder()
    if not folder.is_dir():
        from rig.errors import UsageError

        raise UsageError(f"rig reproduce runs the repository's protocols ({folder}): run it "
                         "from a checkout (pip install -e .)")
    runs = []

    def add(fig, name, spring, preload, freq):
        path = folder / name
        text = read_text_file(path)  # as every file is read: regular, at most 1 MiB
        if quick:
            text = text.replace("modulation_frequency: 0.003 Hz", "modulation_frequency: 0.05 Hz")
            text = text.replace("settle: 5 s, record: 10 s", "settle: 1 s, record: 1 s")
        runs.append(Run(fig, float(spring), float(preload), freq,
                        run_task(path, text, "sim", path.stem, rows="outcome")))

    for spring, _ in SPRINGS:
        add("3", f"dwell-fig3-26hz-k{spring}kN-p0.95.yaml", spring, "0.95", 26.0)
        add("4", f"dwell-fig4-26hz-k{spring}kN-p1.10.yaml", spring, "1.10", 26.0)
    for fig, freq in (("5", 16), ("7", 26)):
        for spring, _ in SPRINGS:
            for p in PRELOADS:
                add(fig, f"sweep-{freq}hz-k{spring}kN-p{p}.yaml", spring, p, float(freq))
    return runs
