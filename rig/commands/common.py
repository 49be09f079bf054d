"""What several verbs read from the command line: the specimen, the excitation, a start state."""

from __future__ import annotations

import argparse
from pathlib import Path

from rig.errors import UsageError


def specimen_args(p: argparse.ArgumentParser) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument("--kappa", type=float, help="axial stiffness ratio k_d L_b / (E_b A_b)")
    g.add_argument("--spring", help="axial spring stiffness k_d, e.g. 42.1kN/m")
    c = p.add_mutually_exclusive_group()
    c.add_argument("--preload-ratio", type=float, help="k_d Delta / P_cr (default 0)")
    c.add_argument("--compression", help="micrometer compression Delta, e.g. 0.26mm")


def motor_from_args(args):
    """The specimen's motor from --kappa/--spring and --preload-ratio/--compression."""
    from rig.files.units import parse_quantity
    from sim.motor import specimen_motor

    if args.kappa is not None and not args.kappa > 0:
        raise UsageError(f"--kappa must be > 0, got {args.kappa}")
    if args.preload_ratio is not None and args.preload_ratio < 0:
        raise UsageError(f"--preload-ratio must be >= 0, got {args.preload_ratio}")
    spring = compression = None
    if args.spring is not None:
        spring = parse_quantity(args.spring, "stiffness").value
        if not spring > 0:
            raise UsageError(f"--spring must be > 0, got {args.spring}")
    if args.compression is not None:
        compression = parse_quantity(args.compression, "length").value
        if compression < 0:
            raise UsageError(f"--compression must be >= 0, got {args.compression}")
    return specimen_motor(spring_stiffness=spring, kappa=args.kappa,
                          preload_ratio=args.preload_ratio, compression=compression)


def excitation(text: str, motor) -> float:
    """Base acceleration amplitude (m/s^2) from a modal force (mN) or an acceleration (g)."""
    from rig.files.units import parse_quantity

    q = parse_quantity(text, "force", "acceleration")
    if q.value < 0:
        raise UsageError(f"excitation must be >= 0, got {text}")
    return q.value if q.dimension == "acceleration" else motor.base_acceleration(q.value)


def initial_state(text: str | None) -> tuple[float | None, float]:

    from rig.files.units import parse_quantity
    if text is None:
        return None, 0.0
    parts = [s.strip() for s in text.split(",")]
    if len(parts) != 2:
        raise UsageError(f"--initial takes DISPLACEMENT,VELOCITY, e.g. 2mm,0mm/s; got {text!r}")
    return (
        parse_quantity(parts[0], "length").value,
        parse_quantity(parts[1], "velocity").value,
    )


def load(args):
    from rig.files.protocol import load_protocol

    return load_protocol(args.protocol, rig_path=args.rig)


def output_folder(path: str | Path, flag: str) -> Path:
    """A folder the command will write into, made if missing and tried with a file of its own
    first: a file in the way, a read-only disk or a folder without permission is a one-line
    error naming the option (exit 2) before any work is done."""
    import os
    import tempfile

    from rig.errors import UsageError

    folder = Path(path)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".rig-probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        why = "a file is in the way" if isinstance(exc, FileExistsError | NotADirectoryError) \
            else (exc.strerror or str(exc))
        raise UsageError(f"{flag} {path}: cannot write there ({why})") from None
    return folder


def new_output_file(path: str | Path, flag: str) -> Path:
    """A file the command will create: never written over, its folder checked as above."""
    from rig.errors import UsageError

    target = Path(path)
    if target.exists() or target.is_symlink():
        raise UsageError(f"{flag} {path} exists: it is never written over; remove it or name "
                         "another file")
    output_folder(target.parent, flag)
    return target
