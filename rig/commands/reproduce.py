"""``rig reproduce``: the paper's Figs 3-8 on the simulated rig into one static HTML report
(:mod:`rig.workflows.reproduce`)."""

from __future__ import annotations

import sys
import time


def main(args) -> int:
    from rig.commands.common import output_folder
    from rig.workflows.campaign.executor import client_for, scheduler_address

    t0 = time.monotonic()
    out = output_folder(args.out, "--out")
    # one cluster for the runs and for their analysis: a local one unless one is named
    client, cluster = client_for(scheduler_address(args.scheduler), args.workers)
    try:
        address = cluster.scheduler_address if cluster is not None else \
            scheduler_address(args.scheduler)
        return _reproduce(args, out, t0, client, address)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _reproduce(args, out, t0: float, client, address: str) -> int:
    from rig.files.config import load_rig
    from rig.run.metadata import software_version
    from rig.session.say import say
    from rig.workflows.campaign.executor import run_tasks
    from rig.workflows.campaign.store import ResultStore
    from rig.workflows.campaign.tasks import analysed_rows
    from rig.workflows.reproduce.html import write_report
    from rig.workflows.reproduce.orbits import ExactOrbits, ahead, from_dwells
    from rig.workflows.reproduce.runs import paper_runs
    from rig.workflows.reproduce.sections import dwell_sections, save_into, sweep_sections
    from rig.workflows.reproduce.theory import fig6_section, fig8_section

    runs = paper_runs(quick=args.quick)
    store = ResultStore(out / "campaign")

    def progress(text: str) -> None:
        if not args.quiet:
            say(text, sys.stderr)

    s = run_tasks([r.task for r in runs], store, "reproduce", address=address,
                  progress=progress)
    failed = [r for r in runs for row in store.rows([r.task.key]) if row["outcome"] !=
              "completed"]
    if failed:
        say(f"{len(failed)} runs did not complete: {', '.join(r.task.label for r in failed)}",
            sys.stderr)
        return 4
    progress(f"runs done in {time.monotonic() - t0:.0f} s; analysing their logs on the "
             "cluster")
    # the runs wrote one row each (rows: outcome); each log is analysed here, once, for the
    # figures and for the store's rows
    folder = out / "campaign"
    logs = [folder / store.rows([r.task.key])[0]["log"] for r in runs]
    futures = client.map(analysed_rows, [r.task for r in runs], ["reproduce"] * len(runs), logs,
                         relative_to=folder, pure=False)
    rig, _ = load_rig()

    def motor_of(run):
        return rig.motor(spring_stiffness=run.spring_kn_m * 1e3, preload_ratio=run.preload)

    def motor_at(spring, preload):
        return rig.motor(spring_stiffness=spring, preload_ratio=preload)

    # the theory the sections compare with, made on the cluster: behind the analyses, and
    # each dwell's from its own analysis (rig.workflows.reproduce.orbits)
    orbits = ExactOrbits()
    orbits.submit(client, ahead(runs, motor_of, motor_at))
    analysed = {}
    with store.locked():
        for r, (results, rows) in zip(runs, client.gather(futures), strict=True):
            store.put(r.task.key, rows)
            analysed[r.task.key] = results
    orbits.add(from_dwells(runs, analysed, motor_of))
    save = save_into(out)
    sections = dwell_sections(runs, analysed, motor_of, save, orbits)
    sections += sweep_sections(runs, analysed, motor_of, save, orbits)
    sections.append(fig6_section(motor_at, save, orbits))
    sections.append(fig8_section(save))
    sections.sort(key=lambda x: x.figure)
    took = time.monotonic() - t0
    quick = ("QUICK: every run shortened (sweeps 17x faster, dwells 1 s): a first look, not "
             "the reproduction. ") if args.quick else ""
    header = [f"{quick}{len(runs)} runs on the simulated rig ({s.skipped} reused from an "
              f"earlier start), analysed and written in {took:.0f} s by {software_version()}.",
              "Theory: the exact periodic orbits of eq 4.10 by continuation, with their Floquet "
              "stability. Simulated rig: the same model integrated with the shaker, sensors, "
              "DAQ, closed-loop control and logging of a real run. Paper: its words and "
              "numbers, some of them hardware measurements."]
    path = write_report(out, sections, header=header)
    say(f"report: {path} ({took:.0f} s)", sys.stdout)
    return 0
