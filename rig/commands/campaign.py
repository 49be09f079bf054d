"""``rig campaign CAMPAIGN.yaml``: a campaign's tasks on Dask, into one Parquet table
(:mod:`rig.workflows.campaign`); ``rig reanalyze`` (:mod:`rig.commands.reanalyze`) shares the
engine."""

from __future__ import annotations

import sys
from pathlib import Path


def run_and_report(tasks, folder: Path, name: str, args) -> int:
    from rig.session.say import say
    from rig.workflows.campaign.executor import run_tasks, scheduler_address
    from rig.workflows.campaign.store import ResultStore

    store = ResultStore(folder)

    def progress(text: str) -> None:
        if not args.quiet:
            say(text, sys.stderr)

    with store.locked():  # a second campaign on this folder: refused (exit 4)
        s = run_tasks(tasks, store, name, address=scheduler_address(args.scheduler),
                      workers=args.workers, progress=progress)
        # written task by task: the campaign's rows are never all in memory at once
        table, n_rows = store.write_table_of([t.key for t in {t.key: t for t in tasks}.values()])
    say(s.text(n_rows), sys.stderr)
    say(f"table: {table}", sys.stdout)
    return 0 if not s.failed else 4


def main(args) -> int:
    from rig.session.say import say
    from rig.workflows.campaign.build import tasks_of
    from rig.workflows.campaign.spec import load_campaign

    c, doc = load_campaign(args.campaign)
    tasks = tasks_of(c, doc)
    folder = Path(args.out) if args.out else Path("campaigns") / c.name
    say(f"campaign {c.name}: {len(tasks)} {c.kind} tasks into {folder}", sys.stderr)
    code = run_and_report(tasks, folder, c.name, args)
    if c.kind == "basins":
        import pyarrow.parquet as pq

        from analysis.basin_plot import basin_figure
        from analysis.plots import save

        t = pq.read_table(folder / "results.parquet").to_pylist()
        b = c.basins
        fig = basin_figure([r["x0_mm"] for r in t], [r["v0_mm_s"] for r in t],
                           [r["attractor"] or r["outcome"] for r in t],
                           title=f"basins: k_d {b.spring / 1e3:g} kN/m, preload ratio "
                                 f"{b.preload:g}, {b.frequency:g} Hz, "
                                 f"{t[0]['excitation_mN']:.3g} mN, {b.periods} periods")
        say(f"plot: {save(fig, folder / 'basins.png')}", sys.stdout)
    return code
