"""The simulated rig's spec string: ``sim:key=value,...`` on top of a rig file's configuration.

Options: ``faults`` (see :mod:`sim.faults`), ``seed``, ``pace`` (real-time factor, 0 =
unpaced), ``latency`` (samples), ``substeps``, ``ideal`` (stiff shaker), ``frame``
(lab|table), ``module`` (delta_sigma|multiplexed).
"""

from __future__ import annotations

import math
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
            cfg = replace(cfg, seed=_number(opts.pop("seed"), "seed", 0, 2**32 - 1, int))
        if "pace" in opts:
            cfg = replace(cfg, pace=_number(opts.pop("pace"), "pace", 0, 100, float))
        if "substeps" in opts:
            cfg = replace(cfg, substeps=_number(opts.pop("substeps"), "substeps", 1, 64, int))
        if "latency" in opts:
            latency = _number(opts.pop("latency"), "latency", 0, 1000, int)
            cfg = replace(cfg, adc=replace(cfg.adc, latency_samples=latency))
        if "module" in opts:
            module = opts.pop("module")
            if module not in ("delta_sigma", "multiplexed"):
                raise ValueError(f"module={module!r}: delta_sigma or multiplexed")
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


def _number(text: str, key: str, lo: float, hi: float, kind):
    """An option's number: ``kind`` (int or float), finite, in [lo, hi]."""
    try:
        value = kind(text)
    except ValueError:
        what = "a whole number" if kind is int else "a number"
        raise ValueError(f"{key}={text!r}: expected {what}") from None
    if not (math.isfinite(value) and lo <= value <= hi):
        raise ValueError(f"{key}={text!r}: allowed from {lo:g} to {hi:g}")
    return value
