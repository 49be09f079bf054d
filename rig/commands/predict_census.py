"""``rig predict --census``: the brute-force scan (:mod:`analysis.census_scan`) at every value
asked, beside the continuation's answer there, and whether the continuation has each
attractor. Exit status 1 when the scan reached a stable orbit of period 1 or 2 that the
continuation does not have.

Few values run in this process; many (:data:`DASK_FROM` or more), or any number with
``--scheduler`` or ``--workers``, run as one Dask task each on the campaigns' cluster (a local
one sized to the machine unless ``--scheduler`` names one).
"""

from __future__ import annotations

import sys

#: From this many values the scan runs on Dask.
DASK_FROM = 8
#: Exit status when the continuation missed a stable attractor.
MISSED_STATUS = 1


def scan(args, d, values: list[float]) -> list:
    """The scan's census at each value (N or Hz), matched to the diagram ``d``."""
    from analysis.census_report import report
    from analysis.census_scan import scan_one

    fixed = d.fixed
    n = len(values)
    jobs = [(d.motor, d.parameter, float(v), fixed) for v in values]
    if n >= DASK_FROM or args.scheduler or args.workers:
        raw = _on_dask(jobs, args)
    else:
        raw = []
        for i, job in enumerate(jobs, 1):
            raw.append(scan_one(*job))
            _progress(f"census: {i}/{n} values integrated")
    return [report(d, c) for c in raw]


def _on_dask(jobs, args) -> list:
    from distributed import as_completed

    from analysis.census_scan import scan_one
    from rig.workflows.campaign.executor import client_for, scheduler_address

    client, cluster = client_for(scheduler_address(args.scheduler), args.workers)
    try:
        workers = len(client.scheduler_info()["workers"])
        _progress(f"census on dask: {workers} workers, {len(jobs)} values")
        futures = [client.submit(scan_one, *job, pure=False) for job in jobs]
        for i, _ in enumerate(as_completed(futures), 1):
            _progress(f"census: {i}/{len(jobs)} values integrated")
        return client.gather(futures)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _progress(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def print_scan(reports, d, unit: str, scale: float) -> int:
    """The scan's table; returns how many stable attractors the continuation missed."""
    from analysis.census_scan import GRID, PERIODS

    starts = reports[0].starts if reports else 0
    print(f"# census (brute force, apart from the continuation): eq 4.10 integrated from "
          f"{starts} starts at each value ({GRID} x {GRID} grid and the well bottoms), "
          f"{PERIODS} periods")
    print(f"# {unit:>8}  what the integrations settle on, and whether the continuation has it")
    missed = others = on = 0
    for c in reports:
        where = f"{c.value * scale:10.3f}"
        for r in c.reached:
            if r.period in (1, 2) and r.orbit is None:
                missed += 1
                print(f"{where}  MISSED by continuation: {r.label()}")
            elif r.orbit is None:
                others += 1
                print(f"{where}  {r.label()} (continuation follows periods 1 and 2 only)")
            else:
                on += 1
                print(f"{where}  continuation has it: {r.label()}")
        reached = [r.orbit for r in c.reached if r.orbit is not None]
        for o in (o for o in d.orbits_at(c.value) if o.stable):
            if not any(_same(o, q) for q in reached):
                print(f"{where}  the continuation's stable {o.velocity_amplitude * 1e3:.1f} "
                      f"mm/s {o.family} orbit: reached from none of the starts")
    total = missed + others + on
    values = f"{len(reports)} value" + ("s" if len(reports) != 1 else "")
    print(f"# census: {total} attractors at {values}: {on} on the continuation's "
          f"stable orbits, {others} of a period above 2 or not periodic, {missed} MISSED")
    return missed


def _same(a, b) -> bool:
    """One orbit: a period-2 orbit is on the diagram once for each of its two section points,
    and a mirror image has the opposite offset."""
    return (a.period == b.period and abs(a.offset - b.offset) < 1e-9
            and abs(a.velocity_amplitude / b.velocity_amplitude - 1) < 1e-6)


def census_dict(c) -> dict:
    """One census (the diagram's or the scan's) for ``--json``."""
    return {"value": c.value, "starts": c.starts, "reached": [{
        "period": r.period, "share": r.share, "starts": r.starts,
        "peak_velocity_mm_s": [v * 1e3 for v in r.peak_velocity],
        "missed": r.period in (1, 2) and r.orbit is None,
        "orbit_velocity_amplitude_mm_s": None if r.orbit is None
        else r.orbit.velocity_amplitude * 1e3} for r in c.reached]}


def status(reports) -> int:
    return MISSED_STATUS if any(c.missed for c in reports) else 0
