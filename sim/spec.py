"""The simulated rig's spec string: ``sim:key=value,...`` on top of a rig file's configuration.

Options: ``faults`` (see :mod:`sim.faults`), ``seed``, ``pace`` (real-time factor, 0 =
unpaced), ``latency`` (samples), ``substeps``, ``ideal`` (stiff shaker), ``frame``
(lab|table), ``module`` (delta_sigma|multiplexed).
"""

from __future__ import annotations

from dataclasses import replace

from drivers.base import BackendSpec, BackendSpecError, parse_bool
from sim.adc import AdcParams
from sim.config import SimConfig
from sim.faults import parse_faults

OPTIONS = ("faults", "seed", "pace", "substeps", "latency", "module", "ideal", "frame")


def config_from_spec(spec: BackendSpec, base: SimConfig) -> SimConfig:
    """``base`` with the spec's options applied. Raises :class:`BackendSpecError`."""
    cfg = base
    opts = dict(spec.options)
    try:
        if "faults" in opts:
            cfg = replace(cfg, faults=cfg.faults + parse_faults(opts.pop("faults")))
        if "seed" in opts:
            cfg = replace(cfg, seed=int(opts.pop("seed")))
        if "pace" in opts:
            cfg = replace(cfg, pace=float(opts.pop("pace")))
        if "substeps" in opts:
            cfg = replace(cfg, substeps=int(opts.pop("substeps")))
        if "latency" in opts:
            cfg = replace(cfg, adc=replace(cfg.adc, latency_samples=int(opts.pop("latency"))))
        if "module" in opts:
            module = opts.pop("module")
            cfg = replace(cfg, adc=AdcParams.x_series() if module == "multiplexed"
                          else AdcParams())
        if "ideal" in opts:
            ideal = parse_bool(opts.pop("ideal"), key="ideal")
            cfg = replace(cfg, shaker=replace(cfg.shaker, ideal=ideal))
        if "frame" in opts:
            cfg = replace(cfg, vibrometer=replace(cfg.vibrometer, frame=opts.pop("frame")))
    except ValueError as exc:
        raise BackendSpecError(f"backend spec {spec.prefix}: {exc}") from None
    if spec.target:
        raise BackendSpecError(f"the simulated rig takes no target, got {spec.target!r}")
    if opts:
        raise BackendSpecError(
            f"unknown option(s) for the simulated rig: {', '.join(sorted(opts))}; known: "
            + ", ".join(OPTIONS))
    return cfg
