"""``rig info``: what a run log holds, and how the run ended."""

from __future__ import annotations

import math

from rig.files.printable import printable


def _line(text: str) -> None:
    """One line of the report: what the log says (written by any software) cannot break it."""
    print(printable(text, one_line=True))


def main(args) -> int:
    from analysis.recording import ON_DEMAND, read

    rec = read(args.log, samples=False)  # the end record counts them
    if not rec.complete or rec.end_meta is None:  # a crashed log: its blocks counted
        rec = read(args.log, samples=ON_DEMAND)
    run = rec.run
    _line(f"log       {rec.path}")
    _line(f"run       {run.protocol} with {run.software}; backend "
          f"{run.backend_spec or run.backend}")
    rig = rec.metadata.get("rig", {})
    revision = rig.get("revision")
    if revision is None:
        revision = rec.rig_config.get("revision")
    current = rig.get("current_revision")
    _line(f"rig       {rig.get('name', '?')}"
          + (f", file {rig['file']}" if rig.get("file") else "")
          + (f", revision {revision}" if revision is not None else "")
          + ("" if current is None or current == revision else
             f" (NOT the current revision {current}: pinned by the protocol)"))
    sp = rec.specimen
    if sp is not None:
        _line(f"specimen  k_d {sp.spring_stiffness_n_per_m / 1e3:.4g} kN/m, kappa "
              f"{sp.kappa:.4g}, preload ratio {sp.preload_ratio:.3g}")
    rate, req = rec.sample_rate_hz, run.requested_rate_hz
    _line(f"rate      {rate:.6g} S/s actual" + (f" (asked {req:g})" if req != rate else ""))
    chans = ", ".join(f"{n} [{rec.channel_meta[n].unit}, {rec.channel_meta[n].role}]"
                      for n in rec.channels)
    _line(f"channels  {chans}")
    # a complete log's end record counts them (no samples were read); a crashed one's blocks
    # were counted (none decoded), and it may hold none
    columns = rec.samples.columns
    samples = columns if columns or rec.end_meta is None else rec.end_meta.samples
    _line(f"data      {samples} samples = {samples / rec.sample_rate_hz:.2f} s; "
          f"{len(rec.events)} events, {len(rec.response)} response windows")
    if rec.end_meta is not None:
        _line(f"outcome   {rec.outcome}: {rec.end_meta.reason}")
        for f in rec.end_meta.failures:
            _line(f"failure   {f}")
    else:
        _line("outcome   CRASHED: the log has no end record (rig recover LOG makes a complete "
              "copy)")
    for p in rec.problems:
        _line(f"problem   {p}")
    _audit(rec)
    from rig.session.supervisor import sidecar

    note = sidecar(args.log)
    if note is not None:
        _line(f"supervisor {str(note.get('what', 'recorded something'))[:300]}")
    if args.events:
        for e in rec.events:
            t = e.get("t")
            t = float(t) if isinstance(t, int | float) and not isinstance(t, bool) else math.nan
            _line(f"  {t:9.3f} s  {str(e.get('kind', ''))[:16]:<16} {str(e.get('message', ''))}")
    return 0 if rec.complete else 4


def _audit(rec) -> None:
    """The audit trail: who, what sample, where, when (wall clock, UTC), each confirmation
    and by whom, and the sensors' calibration dates."""
    from analysis.log_meta import utc

    a = rec.metadata.get("audit", {})
    end = rec.end_meta.finished_unix_ns if rec.end_meta is not None else 0
    _line(f"when      {utc(rec.run.start_unix_ns) or 'unknown'} to {utc(end) or 'unknown'}")
    if a:
        _line(f"operator  {a.get('operator') or '(not given)'}; sample "
              f"{a.get('sample') or '(not given)'}; host {a.get('host', '?')}"
              + (f" (user {a['user']})" if a.get("user") else ""))
        if a.get("sensors"):
            _line(f"sensors   {a['sensors']}")
    for e in rec.events:
        if e.get("kind") == "prompt_confirmed":
            _line(f"confirmed {e.get('wall_utc', 'at an unknown time')} by "
                  f"{e.get('by', 'unknown')}: {str(e.get('message', ''))[:120]}")
