"""Quantities as people write them (``16 Hz``, ``30.4 mN``, ``0.5 g``, ``42.1 kN/m``), in SI.

The text is read by a strict grammar first: one plain decimal number, then a unit expression
(``mm/s/V``, ``kg/m^3``, ``V/(m/s^2)``) that pint resolves (the common ones are looked up in
:mod:`rig.files.unit_table`, pint's own answers, so that pint is imported only for a unit
written otherwise). Nothing is ever evaluated as
arithmetic: ``9**9**9 mN`` or ``10**400 mN`` is refused at once, not computed. This module
adds what a vibration lab means: ``g`` next to an acceleration is standard gravity (pint reads
it as the gram), and an excitation may be given as a modal force or as a base acceleration.
"""

from __future__ import annotations

import functools
import math
import re
import sys
from dataclasses import dataclass
from typing import TYPE_CHECKING

from rig.files.unit_table import KNOWN

if TYPE_CHECKING:
    import pint


def _import_pint():
    """pint, imported for the first unit the table does not know, without the dask it imports
    whenever dask is installed (campaigns need it): about 0.1 s, for dask arrays in quantities,
    which this project never makes. pint asks ``importlib.util.find_spec("dask")``, which
    answers None while ``sys.modules["dask"]`` is None; dask itself is left importable
    afterwards."""
    if "dask" in sys.modules:  # already imported (a campaign's worker): nothing to save
        import pint
        return pint
    sys.modules["dask"] = None
    try:
        import pint
    finally:
        del sys.modules["dask"]
    return pint

#: The dimensions the product uses, each with its SI unit.
DIMENSIONS = {
    "frequency": "Hz",
    "force": "N",
    "acceleration": "m/s^2",
    "length": "m",
    "velocity": "m/s",
    "stiffness": "N/m",
    "time": "s",
    "voltage": "V",
    "current": "A",
    "rate": "dB/s",
    "decibel": "dB",
    "slope": "dB/oct",
    "dimensionless": "",
    "acceleration_psd": "m^2/s^4/Hz",
    "sensitivity_accel": "V/(m/s^2)",
    "sensitivity_velocity": "V/(m/s)",
    "sensitivity_length": "V/m",
    "sensitivity_force": "V/N",
    "mass": "kg",
    "density": "kg/m^3",
    "pressure": "Pa",
    "force_per_voltage": "N/V",
    "velocity_per_voltage": "m/s/V",
    "length_per_voltage": "m/V",
}

_LONE_G = re.compile(r"(?<![A-Za-z_])g(?![A-Za-z_0-9])")
#: "G" (gauss) or "mg" (milligram) where an acceleration is expected: almost surely meant as g.
_SHOUTED_G = re.compile(r"(?<![A-Za-z_])(G|mg)(?![A-Za-z_0-9])")
#: A plain decimal number (at most 3 exponent digits), then optionally a unit expression.
_NUMBER = r"[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][-+]?[0-9]{1,3})?"
_QUANTITY = re.compile(rf"\s*({_NUMBER})\s*(.*?)\s*")
#: A unit expression: names, '/', '*', '.', parentheses, and small integer powers only.
_UNIT = re.compile(r"[A-Za-z_\u00b5\u03bc\u2126\u00b0%]"
                   r"(?:[A-Za-z0-9_\u00b5\u03bc\u2126\u00b0%/*. ()-]|\^-?[1-9]|\*\*-?[1-9])*")
#: The longest text read as a quantity.
MAX_CHARS = 64


class QuantityError(ValueError):
    """A quantity that cannot be read, or has the wrong dimension."""


@functools.lru_cache(maxsize=1)
def registry() -> pint.UnitRegistry:
    """The unit registry, built once per process, when a unit is not in
    :data:`rig.files.unit_table.KNOWN`. pint's own cache (in the user's cache folder) makes
    that 10 ms instead of 200 ms after the first time."""
    pint = _import_pint()
    try:
        ureg = pint.UnitRegistry(autoconvert_offset_to_baseunit=True, cache_folder=":auto:")
    except OSError:  # no writable cache folder: build it from the definitions
        ureg = pint.UnitRegistry(autoconvert_offset_to_baseunit=True)
    ureg.define("decibel_per_second = [] = dB/s")
    return ureg


@dataclass(frozen=True)
class Quantity:
    """A value in SI with the dimension it was read as."""

    value: float
    dimension: str


def _dimension_of(q: pint.Quantity) -> str:
    for name, dimensionality in _dimensionalities().items():
        if q.dimensionality == dimensionality:
            return name
    if q.dimensionless:
        return "dimensionless"
    return str(q.dimensionality).replace("[", "").replace("]", "")


@functools.cache
def _dimensionalities() -> dict:
    """Each named dimension's pint dimensionality (the registry is made once per process)."""
    ureg = registry()
    return {name: ureg.Quantity(1, unit).dimensionality for name, unit in DIMENSIONS.items()
            if name not in ("rate", "decibel", "slope", "dimensionless")}


def parse_quantity(text: str | float | int, *expected: str) -> Quantity:
    """Read ``text`` as one of the ``expected`` dimensions and return it in SI.

    A bare number is accepted only when ``"dimensionless"`` is expected. ``g`` means standard
    gravity wherever an acceleration is expected.
    """
    if not expected:
        raise ValueError("parse_quantity needs at least one expected dimension")
    for e in expected:
        if e not in DIMENSIONS:
            raise ValueError(f"unknown dimension {e!r}")
    allowed = " or ".join(expected)
    if isinstance(text, bool):
        raise QuantityError(f"expected a quantity ({allowed}), got {text!r}")
    if isinstance(text, int | float):
        if "dimensionless" in expected:
            return Quantity(float(text), "dimensionless")
        raise QuantityError(
            f"{text!r} has no unit; expected {allowed}, e.g. '{_example(expected[0])}'"
        )
    if not isinstance(text, str) or not text.strip():
        raise QuantityError(f"expected a quantity ({allowed}), got {text!r}")
    raw = text.strip()
    if len(raw) > MAX_CHARS:
        raise QuantityError(f"{raw[:MAX_CHARS]!r}...: too long for a quantity")
    return _parse_text(raw, tuple(expected))


@functools.lru_cache(maxsize=4096)
def _parse_text(raw: str, expected: tuple[str, ...]) -> Quantity:
    """``parse_quantity`` of a stripped text, remembered: a rig file's revisions are read
    together and repeat their quantities, and pint takes about 1 ms a parse (a Quantity is
    frozen: the same object serves every caller)."""
    allowed = " or ".join(expected)
    m = _QUANTITY.fullmatch(raw)
    if m is None:
        raise QuantityError(f"cannot read {raw!r} as a quantity ({allowed}): write a number and "
                            f"a unit, e.g. '{_example(expected[0])}'")
    number = _number(m.group(1), raw)
    unit_text = m.group(2)
    if "rate" in expected and re.fullmatch(r"dB\s*/\s*s", unit_text):
        return Quantity(number, "rate")
    if "decibel" in expected and unit_text == "dB":
        return Quantity(number, "decibel")
    if "slope" in expected and re.fullmatch(r"dB\s*/\s*oct(ave)?", unit_text):
        return Quantity(number, "slope")
    if unit_text and _UNIT.fullmatch(unit_text) is None:
        raise QuantityError(f"cannot read {raw!r} as a quantity ({allowed}): {unit_text!r} is "
                            "not a unit (names, '/', '*', '^' with a small power)")
    gravity = any(e in expected for e in ("acceleration", "sensitivity_accel",
                                          "acceleration_psd"))
    if gravity and _SHOUTED_G.search(unit_text):
        raise QuantityError(f"{raw!r}: 'G' is the gauss, and 'mg' the milligram; did you mean "
                            "g (standard gravity) or milli-g (write 'mg_n' or '0.001 g')?")
    src = _LONE_G.sub("g_n", unit_text) if gravity else unit_text
    known = KNOWN.get(src)
    if known is not None:  # pint's answer, without loading pint (rig.files.unit_table)
        dim, scale = known
        _check_dimension(raw, dim, not src, expected)
        return _finite(raw, number * scale, dim)
    ureg = registry()
    try:
        q = ureg.Quantity(number, ureg.parse_units(src) if src else ureg.dimensionless)
        dim = _dimension_of(q)
        unitless = q.unitless
    except Exception as exc:  # pint raises several unrelated types for bad input
        raise QuantityError(f"cannot read {raw!r} as a quantity ({allowed}): {exc}") from None
    _check_dimension(raw, dim, unitless, expected)
    unit = DIMENSIONS[dim]
    try:
        value = float(q.to(unit).magnitude) if unit else float(q.to("").magnitude)
    except Exception as exc:  # e.g. logarithmic units that do not convert
        raise QuantityError(f"cannot read {raw!r} as {dim}: {exc}") from None
    return _finite(raw, value, dim)


def _check_dimension(raw: str, dim: str, unitless: bool, expected: tuple[str, ...]) -> None:
    allowed = " or ".join(expected)
    if dim == "dimensionless" and "dimensionless" not in expected and unitless:
        example = _example(expected[0])
        raise QuantityError(f"{raw!r} has no unit; expected {allowed}, e.g. '{example}'")
    if dim not in expected:
        raise QuantityError(f"{raw!r} is a {dim}; expected {allowed}")


def _finite(raw: str, value: float, dim: str) -> Quantity:
    if not math.isfinite(value):
        raise QuantityError(f"{raw!r} is not a finite number")
    return Quantity(value, dim)


def _number(s: str, raw: str) -> float:
    value = float(s)  # the grammar admits only what float() reads
    if not math.isfinite(value):
        raise QuantityError(f"{raw!r} is not a finite number")
    return value


def _example(dim: str) -> str:
    return {
        "frequency": "16 Hz",
        "force": "30 mN",
        "acceleration": "0.5 g",
        "length": "0.26 mm",
        "velocity": "1500 mm/s",
        "stiffness": "42.1 kN/m",
        "time": "5 s",
        "voltage": "2 V",
        "current": "2 mA",
        "rate": "6 dB/s",
        "decibel": "1 dB",
        "slope": "-6 dB/oct",
        "acceleration_psd": "0.01 g^2/Hz",
        "dimensionless": "0.95",
        "sensitivity_accel": "100 mV/g",
        "sensitivity_velocity": "10 mV/(mm/s)",
        "sensitivity_length": "1 V/mm",
        "sensitivity_force": "22.5 mV/N",
        "mass": "32.5 g",
        "density": "8000 kg/m^3",
        "pressure": "180 GPa",
        "force_per_voltage": "50 N/V",
        "velocity_per_voltage": "125 mm/s/V",
        "length_per_voltage": "320 um/V",
    }.get(dim, "1")


#: The most points a ``from:to:count`` range may ask for.
MAX_RANGE_COUNT = 100_000


def parse_range(text: str, *expected: str, max_count: int = MAX_RANGE_COUNT
                ) -> tuple[Quantity, Quantity, int]:
    """``from:to:count`` (e.g. ``0mN:40mN:401``) -> (start, stop, count); a count above
    ``max_count`` is refused before anything is built."""
    parts = text.split(":")
    if len(parts) != 3:
        raise QuantityError(f"{text!r}: expected START:STOP:COUNT, e.g. 0mN:40mN:401")
    a = parse_quantity(parts[0], *expected)
    b = parse_quantity(parts[1], *expected)
    if a.dimension != b.dimension:
        raise QuantityError(f"{text!r}: start and stop have different dimensions")
    try:
        count = int(parts[2])
    except ValueError:
        raise QuantityError(f"{text!r}: count {parts[2]!r} is not a whole number") from None
    if count < 1:
        raise QuantityError(f"{text!r}: count must be >= 1")
    if count > max_count:
        raise QuantityError(f"{text!r}: count {count} is more than {max_count}: refused")
    return a, b, count
