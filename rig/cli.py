"""The ``rig`` command line: argument parsing and dispatch only.

Each verb's work is the ``main(args)`` of its module in :mod:`rig.commands`, imported when the
verb runs. Errors the user can fix (:class:`rig.errors.UsageError`, unit errors, file and log
errors) are printed as one line with exit status 2; backend errors with exit status 3.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from rig.commands.common import specimen_args
from rig.errors import IncompleteError, UsageError
from rig.files.printable import SafeStream


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="rig", description="Shaker rig controller")
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("simulate", help="open-loop sine on the simulated rig: steady response")
    s.add_argument("--frequency", required=True, help="drive frequency, e.g. 26Hz")
    s.add_argument("--excitation", required=True,
                   help="modal force (30.4mN) or base acceleration amplitude (0.5g)")
    specimen_args(s)
    s.add_argument("--duration", default="20s", help="simulated time (default 20s)")
    s.add_argument("--initial", help="beam start DISPLACEMENT,VELOCITY, e.g. 2mm,0mm/s")
    s.add_argument("--well", type=int, choices=(1, -1), default=1,
                   help="static well to start in when bistable and --initial is not given")
    s.add_argument("--ideal-shaker", action="store_true",
                   help="the base follows the command exactly (no specimen reaction)")
    s.add_argument("--frame", choices=("lab", "table"), help="vibrometer frame")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--json", action="store_true", help="machine-readable output")
    s.set_defaults(verb="simulate")

    s = sub.add_parser("predict", help="theory: harmonic balance of eq 4.10, Floquet-checked")
    s.add_argument("--frequency", required=True, help="drive frequency, e.g. 16Hz")
    s.add_argument("--excitation", required=True,
                   help="one level (5.82mN, 0.1g) or FROM:TO:COUNT (0mN:40mN:401)")
    specimen_args(s)
    s.add_argument("--eta-a", type=float, help="aerodynamic factor (default Table 1: 1.0)")
    s.add_argument("--one-term-only", action="store_true",
                   help="skip the exact (shooting/Floquet) check")
    s.add_argument("--json", action="store_true", help="machine-readable output")
    s.add_argument("--plot", help="write the response curve to this image file (PNG, PDF, SVG)")
    s.add_argument("--census", action="store_true",
                   help="also integrate eq 4.10 from a dense grid of starts at every value "
                   "asked and say whether the continuation has each attractor reached (exit "
                   "status 1 if it misses a stable one; on Dask from 8 values)")
    s.add_argument("--scheduler", help="--census on an existing Dask cluster, tcp://HOST:PORT")
    s.add_argument("--workers", type=int, help="--census on a local Dask cluster of N workers")
    s.set_defaults(verb="predict")

    s = sub.add_parser("aero", help="supported mass and aerodynamic power against frequency "
                       "(eqs 5.1-5.2, Fig. 8)")
    s.add_argument("--excitation", default="50mN", help="modal force (default 50mN)")
    s.add_argument("--preload-ratio", type=float, default=0.95)
    s.add_argument("--frequencies", default="5Hz:60Hz:111", help="FROM:TO:COUNT")
    s.add_argument("--kappa-min", type=float, default=0.001)
    s.add_argument("--kappa-max", type=float, default=0.1)
    s.add_argument("--curves", type=int, default=5)
    s.add_argument("--eta", type=float, default=None,
                   help="motor damping (default: the value section 5.2 uses)")
    s.add_argument("--plot", help="write the figure to this file")
    s.set_defaults(verb="aero")

    s = sub.add_parser("run", help="run a protocol (simulated rig unless --backend)",
                       epilog="exit status: 0 completed; 2 bad input, nothing run; 3 error "
                       "(device, software, log); 4 aborted (a limit, a fault, a declined "
                       "prompt); 130 interrupted (a signal or an operator's abort)")
    s.add_argument("protocol", nargs="?", help="protocol file (default: the built-in Fig. 5d "
                   "sweep)")
    s.add_argument("--backend", default="sim", help="backend spec: sim, sim:faults=..., "
                   "nidaq:cDAQ1")
    s.add_argument("--rig", help="rig file (default: the protocol's)")
    s.add_argument("--out", help="log folder or .mcap file (default: runs/)")
    s.add_argument("--yes", action="store_true", help="confirm every prompt (unattended)")
    s.add_argument("--quiet", action="store_true", help="no progress display")
    s.add_argument("--live", nargs="?", const="127.0.0.1:8765", metavar="HOST:PORT",
                   help="serve the run to Foxglove over its WebSocket protocol (default "
                   "127.0.0.1:8765); its 'abort' service ramps the run down like Ctrl-C")
    s.add_argument("--no-vibrometer", action="store_true",
                   help="hardware runs: do not set up the vibrometer over RS-232")
    s.add_argument("--supervisor", choices=("auto", "on", "off"), default="auto",
                   help="run under a supervisor process that sets 0 V if the run dies "
                   "(auto: on hardware)")
    s.add_argument("--with", dest="plugins", action="append", default=[], metavar="NAME",
                   help="add an installed subscriber to the run (the rig.subscribers entry "
                   "points; built in: events, the events as JSON lines beside the log); "
                   "repeatable")
    s.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    s.add_argument("--strict", action="store_true",
                   help="refuse to run on a sensor whose calibration is past due")
    s.add_argument("--report", action="store_true",
                   help="write the run's test report beside its log (LOG.html)")
    s.add_argument("--operator", default="",
                   help="who runs it, for the audit trail (default: the rig file's lab.operator)")
    s.add_argument("--sample", default="",
                   help="the sample (specimen) tested, for the audit trail (default: the rig "
                   "file's lab.sample)")
    s.set_defaults(verb="run")

    s = sub.add_parser("devices", help="list DAQ devices and VISA resources")
    s.add_argument("--visa-backend", default=None,
                   help="pyvisa backend: @py (pyvisa-py) or '' (NI-VISA); default: the rig "
                   "file's (vibrometer.visa_backend)")
    s.add_argument("--rig", help="rig file whose VISA backend to use (default: the paper's)")
    s.add_argument("--check", metavar="RIGFILE",
                   help="compare the devices with what RIGFILE asks for (modules, channels, "
                   "IEPE, rates, ranges, the vibrometer's answers); exit 1 on a mismatch")
    s.add_argument("--no-vibrometer", action="store_true",
                   help="--check: leave the vibrometer out")
    s.set_defaults(verb="devices")

    s = sub.add_parser("check", help="validate a protocol and dry-run its plan")
    s.add_argument("protocol", nargs="?")
    s.add_argument("--rig")
    s.add_argument("--plot", help="folder for the figures of its sine profiles")
    s.set_defaults(verb="check")

    s = sub.add_parser("info", help="what a run log holds, and how the run ended")
    s.add_argument("log")
    s.add_argument("--events", action="store_true", help="list the events")
    s.set_defaults(verb="info")

    s = sub.add_parser("analyze", help="reanalyse a run log: tables, --json, --plot")
    s.add_argument("log")
    s.add_argument("--json", action="store_true")
    s.add_argument("--plot", help="folder for the figures")
    s.add_argument("--bandwidth", default="1 Hz",
                   help="a swept sine's tracking-filter bandwidth (default 1 Hz)")
    s.set_defaults(verb="analyze")

    for verb, help_, arg, arg_help in (
            ("campaign", "run a campaign (runs, predictions, basins) on Dask into one Parquet "
             "table", "campaign", "the campaign file"),
            ("reanalyze", "rig analyze over an archive of logs, in parallel, into one Parquet "
             "table", "logs", "a folder (searched for .mcap) or a glob")):
        s = sub.add_parser(verb, help=help_)
        s.add_argument(arg, help=arg_help)
        s.add_argument("--out", help="the result folder (default: campaigns/NAME)")
        s.add_argument("--scheduler", help="an existing Dask cluster, tcp://HOST:PORT (default: "
                       "DASK_SCHEDULER_ADDRESS, else a local cluster)")
        s.add_argument("--workers", type=int, help="local cluster: worker processes "
                       "(default: one per core)")
        s.add_argument("--quiet", action="store_true", help="no progress lines")
        s.set_defaults(verb=verb)

    s = sub.add_parser("reproduce", help="the paper's Figs 3-8 on the simulated rig, into one "
                       "static HTML report")
    s.add_argument("--out", default="report", help="the report's folder (default report/)")
    s.add_argument("--quick", action="store_true",
                   help="every run shortened (sweeps 17x faster): a first look, not the paper's")
    s.add_argument("--scheduler", help="an existing Dask cluster, tcp://HOST:PORT")
    s.add_argument("--workers", type=int, help="local cluster: worker processes")
    s.add_argument("--quiet", action="store_true")
    s.set_defaults(verb="reproduce")

    s = sub.add_parser("calibrate", help="commission a rig: latency, accelerometer, shaker, "
                       "vibrometer, the specimen's mode; writes the rig file's next revision",
                       epilog="Each workflow runs on the rig (the simulated one unless "
                       "--backend), prompts for what a person must do, checks its result, and "
                       "writes NAME.rN.yaml beside the rig file with the old values in its "
                       "history. The rig file itself is never written over.")
    s.add_argument("workflow", choices=("latency", "accelerometer", "shaker", "vibrometer",
                                        "mode"))
    s.add_argument("--rig", help="the rig file to calibrate (default: the paper's)")
    s.add_argument("--backend", default="sim", help="backend spec: sim, nidaq:cDAQ1")
    s.add_argument("--out", help="log folder or .mcap file (default: runs/)")
    s.add_argument("--rig-out", help="where to write the new revision (default NAME.rN.yaml "
                   "beside the rig file; for the built-in rig, in this folder)")
    s.add_argument("--dry-run", action="store_true", help="run and report; write no rig file")
    s.add_argument("--yes", action="store_true", help="confirm every prompt (unattended)")
    s.add_argument("--spring", help="the specimen's spring (default: the rig's stiffest)")
    s.add_argument("--preload-ratio", type=float, default=0.0)
    s.add_argument("--level", help="base acceleration (default: the workflow's own)")
    s.add_argument("--reference", default="1 g@159.2 Hz",
                   help="accelerometer: the calibrator's level and frequency")
    s.add_argument("--tolerance", default="2%", help="checks against the file's values")
    s.add_argument("--range", default="5 Hz:80 Hz", help="shaker: the sweep's range")
    s.add_argument("--plot", help="folder for the workflow's figure")
    s.add_argument("--accept", action="store_true",
                   help="make the new revision current: the next runs use it (without: it "
                   "waits for rig accept)")
    s.add_argument("--operator", default="", help="who accepts it (for the record)")
    s.set_defaults(verb="calibrate")

    s = sub.add_parser("accept", help="make a rig file's revision current (after showing its "
                       "changes): runs use it from then on")
    s.add_argument("revision", help="the revision's file, e.g. rigs/harne-wang-2015.r2.yaml")
    s.add_argument("--yes", action="store_true", help="accept without asking")
    s.add_argument("--operator", default="", help="who accepts it (for the record)")
    s.set_defaults(verb="accept")

    s = sub.add_parser("report", help="the run's test report: one self-contained HTML page")
    s.add_argument("log")
    s.add_argument("--out", help="the page to write (default: LOG with .html)")
    s.set_defaults(verb="report")

    s = sub.add_parser("catalog", help="index a folder tree of logs into a SQLite catalog and "
                       "search it by metadata")
    s.add_argument("archive", help="the folder of logs (searched recursively)")
    s.add_argument("--db", help="the catalog file (default ARCHIVE/catalog.sqlite)")
    s.add_argument("--query", nargs="+", metavar="KEY=VALUE",
                   help="runs matching every term: protocol, outcome, operator, sample, "
                   "spring (kN/m), preload, since, before (ISO dates), valid, rig, kind "
                   "(a step kind the run reached)")
    s.add_argument("--sql", help="plain SQL on the tables runs and steps (read-only)")
    s.add_argument("--reindex", action="store_true",
                   help="index before the query (a query alone reads the catalog as it is)")
    s.add_argument("--json", action="store_true", help="the rows as JSON")
    s.set_defaults(verb="catalog")

    s = sub.add_parser("serve", help="replay a run log to Foxglove over its WebSocket protocol, "
                       "with playback control")
    s.add_argument("log")
    s.add_argument("--live", default="127.0.0.1:8765", metavar="HOST:PORT",
                   help="where to listen (default 127.0.0.1:8765)")
    s.add_argument("--speed", type=float, default=1.0, help="replay speed (default 1)")
    s.set_defaults(verb="serve")

    s = sub.add_parser("layout", help="write the Foxglove layout for a run (signals, control, "
                       "response, events)")
    s.add_argument("file", nargs="?", help="the .json to write (default: print it)")
    s.set_defaults(verb="layout")

    s = sub.add_parser("recover", help="turn a crashed log into a complete, indexed one")
    s.add_argument("log")
    s.add_argument("--out")
    s.set_defaults(verb="recover")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(argv)
    args.argv = argv  # as given: a supervised run's worker gets exactly these
    # whatever a command prints, text from files and logs included: no raw control characters
    saved = sys.stdout, sys.stderr
    sys.stdout, sys.stderr = SafeStream(sys.stdout), SafeStream(sys.stderr)
    try:
        return _main(args)
    finally:
        sys.stdout, sys.stderr = saved


def _main(args) -> int:
    try:
        return importlib.import_module(f"rig.commands.{args.verb}").main(args)
    except BrokenPipeError:  # output piped into `head` and closed: not an error
        sys.stderr.close()
        return 0
    except UsageError as exc:
        print(f"rig {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except IncompleteError as exc:
        print(f"rig {args.command}: error: {exc}", file=sys.stderr)
        return exc.status
    except ValueError as exc:  # QuantityError, FileError, LogError: errors about inputs
        from analysis.logformat import LogError
        from rig.files.units import QuantityError
        from rig.files.yamlfile import FileError

        if not isinstance(exc, QuantityError | FileError | LogError):
            raise
        print(f"rig {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        from drivers.base import BackendError

        if not isinstance(exc, BackendError):
            raise
        print(f"rig {args.command}: error: {exc}", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print(f"rig {args.command}: interrupted", file=sys.stderr)
        return 130


def entry() -> None:
    """The console script's and ``python -m rig.cli``'s start: :func:`main`, then the process
    ends without the interpreter's teardown (:mod:`rig.quick_exit`)."""
    from rig.quick_exit import quick_exit

    try:
        code = main()
    except SystemExit as exc:  # argparse's --help and usage errors
        code = exc.code
    quick_exit(code)


if __name__ == "__main__":
    entry()
