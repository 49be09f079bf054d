"""The exact orbits the report's sections ask for, computed on the cluster ahead of them.

Each figure compares runs with the stable exact orbits of eq 4.10 at a drive (a dwell's
measured level, 30 mN on the sweeps at preload 0.95, Fig. 6's three preloads). Each is a
continuation of about half a second to a second; made one after the other in the report's
process they took 11 s of ``rig reproduce`` while the cluster's workers waited. :func:`wanted`
lists the drives the sections will ask for; :meth:`ExactOrbits.compute` makes them on the
cluster, in parallel; the sections then look each one up. A drive not computed ahead is
computed where it is asked (:attr:`ExactOrbits.computed_here` counts them: a test holds it at
zero, so the list and the sections cannot drift apart unseen).
"""

from __future__ import annotations

from rig.workflows.reproduce.sections import dwell_step, exact_orbits, sweep_result

#: Fig. 6's drive: 16 Hz, 5.82 mN, the softest suspension (42.1 kN/m) at three preloads.
FIG6 = (42.1e3, (0.75, 0.95, 1.10), 16.0, 5.82e-3)


def wanted(runs, analysed, motor_of, motor_at) -> list[tuple]:
    """(motor, frequency Hz, force N) of every exact orbit the sections will ask for."""
    out = []
    for run in runs:
        if run.figure in ("3", "4"):
            item = dwell_step(analysed[run.task.key]).results[-1]
            out.append((motor_of(run), 26.0, item["excitation_mN"] * 1e-3))
        elif run.preload == 0.95:
            r = sweep_result(analysed[run.task.key])
            if any(x["direction"] == "up" and x["periodic"] for x in r.windows):
                out.append((motor_of(run), run.frequency_hz, 30e-3))
    spring, preloads, freq, force = FIG6
    out += [(motor_at(spring, p), freq, force) for p in preloads]
    return out


class ExactOrbits:
    """``exact_orbits(motor, frequency, force)``, looked up where computed ahead."""

    def __init__(self) -> None:
        self._known: dict[tuple, list] = {}
        self.computed_here = 0

    def compute(self, client, drives: list[tuple]) -> None:
        """Make the orbits of ``drives`` on ``client``'s cluster, all at once."""
        drives = list(dict.fromkeys(drives))
        if drives:
            motors, freqs, forces = zip(*drives, strict=True)
            futures = client.map(exact_orbits, motors, freqs, forces, pure=False)
            self._known.update(zip(drives, client.gather(futures), strict=True))

    def __call__(self, motor, frequency_hz: float, force: float) -> list:
        key = (motor, frequency_hz, force)
        if key not in self._known:
            self.computed_here += 1
            self._known[key] = exact_orbits(motor, frequency_hz, force)
        return self._known[key]
