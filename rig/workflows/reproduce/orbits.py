"""The exact orbits the report's sections ask for, made on the cluster beside the analyses.

Each figure compares runs with the stable exact orbits of eq 4.10 at a drive: a dwell's
measured level, 30 mN on the two sweeps of Fig. 5's amplification (preload 0.95), Fig. 6's
three preloads. Each is a continuation of a fraction of a second to a second.

- A dwell's orbits come from its own analysis: to label the dwell's response, the analysis made
  the exact diagram to 1.05 times the measured level with a start of its own at that level
  (``rig.planning.steps.orbit_labels``), which is the diagram :func:`exact_orbits` would make,
  and that start besides. :func:`from_dwells` reads the orbits at the level off it.
- The others do not depend on any analysis: :func:`ahead` lists them, and
  :meth:`ExactOrbits.submit` puts them on the cluster behind the logs' analyses, so they fill
  its last seconds instead of following them (Fig. 5's two sweeps of its amplification at
  30 mN are asked for; the section uses them when their up sweeps have periodic windows).

The sections then look each one up. A drive neither submitted nor read off a dwell's analysis
is computed where it is asked (:attr:`ExactOrbits.computed_here` counts them: a test holds it
at zero, so the lists and the sections cannot drift apart unseen).
"""

from __future__ import annotations

from rig.workflows.reproduce.sections import (
    AMPLIFICATION,
    AMPLIFICATION_FORCE,
    dwell_step,
    exact_orbits,
    kappa_of,
)

#: Fig. 6's drive: 16 Hz, 5.82 mN, the softest suspension (42.1 kN/m) at three preloads.
FIG6 = (42.1e3, (0.75, 0.95, 1.10), 16.0, 5.82e-3)


def ahead(runs, motor_of, motor_at) -> list[tuple]:
    """(motor, frequency Hz, force N) of the orbits that do not wait for an analysis."""
    out = [(motor_of(run), run.frequency_hz, AMPLIFICATION_FORCE) for run in runs
           if run.figure == "5" and run.preload == 0.95
           and kappa_of(run.spring_kn_m) in AMPLIFICATION]
    spring, preloads, freq, force = FIG6
    return out + [(motor_at(spring, p), freq, force) for p in preloads]


def from_dwells(runs, analysed, motor_of) -> dict[tuple, list]:
    """Each dwell's stable orbits at its measured level, from its analysis's exact diagram,
    keyed as the sections ask: (motor, 26 Hz, the level)."""
    out = {}
    for run in runs:
        if run.figure not in ("3", "4"):
            continue
        step = dwell_step(analysed[run.task.key])
        item = step.results[-1]
        force = item["excitation_mN"] * 1e-3
        if step.theory is not None and item.get("frequency_hz") == run.frequency_hz:
            out[(motor_of(run), run.frequency_hz, force)] = [
                o for o in step.theory.orbits_at(force) if o.stable]
    return out


class ExactOrbits:
    """``exact_orbits(motor, frequency, force)``, looked up where made ahead."""

    def __init__(self) -> None:
        self._known: dict[tuple, list] = {}
        self._pending: dict = {}
        self.computed_here = 0

    def submit(self, client, drives: list[tuple]) -> None:
        """Start the orbits of ``drives`` on ``client``'s cluster (gathered on first use)."""
        drives = [d for d in dict.fromkeys(drives) if d not in self._known]
        if drives:
            motors, freqs, forces = zip(*drives, strict=True)
            futures = client.map(exact_orbits, motors, freqs, forces, pure=False)
            self._pending.update(zip(drives, futures, strict=True))

    def add(self, known: dict[tuple, list]) -> None:
        """Orbits had otherwise (:func:`from_dwells`)."""
        self._known.update(known)

    def __call__(self, motor, frequency_hz: float, force: float) -> list:
        key = (motor, frequency_hz, force)
        if key not in self._known:
            if key in self._pending:
                self._known[key] = self._pending.pop(key).result()
            else:
                self.computed_here += 1
                self._known[key] = exact_orbits(motor, frequency_hz, force)
        return self._known[key]
