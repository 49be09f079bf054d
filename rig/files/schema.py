"""Declarative validation of the files people write (pydantic), in people's units.

``Q("frequency", unit="Hz", gt=0, le=200)`` is a field type that reads ``"16 Hz"`` into SI and
checks the range, and its errors quote the range in the unit given. :func:`validate` turns
pydantic's errors into a :class:`~rig.files.yamlfile.FileError` with file, line and key, including
unknown keys (with the allowed ones listed) and missing keys.
"""

from __future__ import annotations

import math
import re
from typing import Annotated, Any

from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Strict,
    ValidationError,
)

from drivers.base import STANDARD_GRAVITY
from rig.files.printable import no_control
from rig.files.units import QuantityError, parse_quantity, registry
from rig.files.yamlfile import Document, FileError, key_path

#: A name that is printed on terminals (a protocol's, a campaign's): no control characters.
Name = Annotated[str, AfterValidator(no_control)]


class Model(BaseModel):
    """Base of every file model: unknown keys are errors; models are immutable."""

    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)


def _to_unit(value_si: float, dimension: str, unit: str) -> float:
    if dimension == "acceleration" and unit == "g":
        return value_si / STANDARD_GRAVITY
    if dimension == "acceleration_psd" and unit == "g^2/Hz":
        return value_si / STANDARD_GRAVITY**2
    if dimension in ("dimensionless", "rate", "decibel", "slope") or not unit:
        return value_si
    from rig.files.units import DIMENSIONS

    return float(registry().Quantity(value_si, DIMENSIONS[dimension]).to(unit).magnitude)


def Q(  # noqa: N802 - reads like a type
    *dimensions: str,
    unit: str = "",
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
):
    """A quantity field: parsed from text with units, stored as an SI float.

    Bounds are in SI; ``unit`` is how errors show them. A bare number is accepted only for
    ``"dimensionless"``.
    """
    dims = dimensions or ("dimensionless",)

    def parse(value: Any) -> float:
        if isinstance(value, float | int) and not isinstance(value, bool) and \
                "dimensionless" not in dims:
            raise ValueError(f"{value!r} has no unit; write it with one, e.g. "
                             f"'{value} {unit}'" if unit else f"{value!r} has no unit")
        try:
            q = parse_quantity(value, *dims)
        except QuantityError as exc:
            raise ValueError(str(exc)) from None
        v = q.value
        if not math.isfinite(v):
            raise ValueError(f"{value!r} is not a finite number")

        def show(x: float) -> str:
            return f"{_to_unit(x, q.dimension, unit):g} {unit}".strip()

        lo = ge if ge is not None else gt
        hi = le if le is not None else lt
        ok = (gt is None or v > gt) and (ge is None or v >= ge) and \
             (lt is None or v < lt) and (le is None or v <= le)
        if not ok:
            if lo is not None and hi is not None:
                rng = f"allowed {'above' if gt is not None else 'from'} {show(lo)} " \
                      f"{'below' if lt is not None else 'to'} {show(hi)}"
            elif lo is not None:
                rng = f"must be {'above' if gt is not None else 'at least'} {show(lo)}"
            else:
                rng = f"must be {'below' if lt is not None else 'at most'} {show(hi)}"
            raise ValueError(f"{value!r} is out of range: {rng}")
        return v

    return Annotated[float, BeforeValidator(parse)]


def validate(model: type[BaseModel], doc: Document, data: Any = None, prefix: tuple = ()):
    """Validate ``data`` (default: the whole document) against ``model``.

    ``prefix`` is where ``data`` sits in the document, so errors name file, line and key.
    """
    try:
        return model.model_validate(doc.data if data is None else data)
    except ValidationError as exc:
        raise FileError(doc.path, [_problem(model, doc, err, prefix)
                                   for err in exc.errors()]) from None


def _as_written(data: Any, loc: tuple) -> tuple:
    """``loc`` with each list index that the file wrote as a mapping's key replaced by that
    key (a mapping a model reads as a list: the rig files' channels before the list)."""
    out, node = [], data
    for part in loc:
        if isinstance(part, int) and isinstance(node, dict) and 0 <= part < len(node):
            part = list(node)[part]
        out.append(part)
        node = node.get(part) if isinstance(node, dict) else \
            node[part] if isinstance(node, list) and isinstance(part, int) and \
            0 <= part < len(node) else None
    return tuple(out)


def _problem(model, doc: Document, err: dict, prefix: tuple) -> tuple[int | None, str, str]:
    inner = tuple(err["loc"])
    loc = _as_written(doc.data, (*prefix, *inner))
    kind = err["type"]
    key = key_path(loc)
    if kind == "extra_forbidden":
        allowed = _allowed_keys(model, inner[:-1])
        hint = f"; allowed keys here: {', '.join(allowed)}" if allowed else ""
        return doc.line_of(loc), key, f"unknown key{hint}"
    if kind == "missing":
        return doc.line_of(loc[:-1]), key, "missing (required)"
    msg = err["msg"]
    for head in ("Value error, ", "Assertion failed, "):
        if msg.startswith(head):
            msg = msg[len(head):]
    if kind == "string_type" and isinstance(err.get("input"), bool):
        msg = ("expected text, got true/false: YAML reads a bare yes, no, on, off, true or "
               "false as a truth value; put the text in quotes")
    elif kind in ("model_type", "dict_type", "model_attributes_type"):
        msg = f"expected a mapping of keys, got {_kind(err.get('input'))}"
    elif kind in ("list_type", "tuple_type"):
        msg = f"expected a list, got {_kind(err.get('input'))}"
    return doc.line_of(loc), key, msg


def _kind(value) -> str:
    return {str: "text", int: "a number", float: "a number", list: "a list", dict: "a mapping",
            type(None): "nothing", bool: "true/false"}.get(type(value), type(value).__name__)


def _allowed_keys(model, loc) -> list[str]:
    """Field names of the (nested) model at ``loc``, for the error message."""
    current = model
    for part in loc:
        if isinstance(part, int):
            continue
        fields = getattr(current, "model_fields", {})
        if part not in fields:
            return []
        current = _inner_model(fields[part].annotation)
        if current is None:
            return []
    return sorted(getattr(current, "model_fields", {}))


def _inner_model(annotation):
    import typing

    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in typing.get_args(annotation):
        found = _inner_model(arg)
        if found is not None:
            return found
    return None


#: A whole number as written: true, false and 1.0 are not counts.
Count = Annotated[int, Strict()]
#: true or false as written (not 0, 1, "yes").
Flag = Annotated[bool, Strict()]

#: Drive frequencies: an APS 400-class shaker does DC to about 200 Hz; below 1 Hz the
#: controller's tracking window (whole cycles) would be longer than a person waits.
MIN_FREQUENCY_HZ = 1.0
MAX_FREQUENCY_HZ = 200.0
#: The longest a step may last, s (a week): no value can make a run's duration overflow.
MAX_STEP_S = 7 * 24 * 3600.0


def _level(value: Any) -> tuple[float, str]:
    if isinstance(value, int | float) and not isinstance(value, bool):
        raise ValueError(f"{value!r} has no unit; write a modal force ('30 mN') or a base "
                         "acceleration ('0.5 g')")
    try:
        q = parse_quantity(value, "force", "acceleration")
    except QuantityError as exc:
        raise ValueError(str(exc)) from None
    if q.value < 0:
        raise ValueError(f"{value!r} is out of range: must be at least 0")
    return (q.value, q.dimension)


_SWEEP_RATE = re.compile(r"\s*([0-9]+(?:\.[0-9]*)?|\.[0-9]+)\s*(oct|Hz)\s*/\s*(min|s)\s*")


def _sweep_rate(value: Any) -> tuple[float, str]:
    m = _SWEEP_RATE.fullmatch(value) if isinstance(value, str) else None
    if m is None:
        raise ValueError(f"{value!r} is not a sweep rate: write octaves per minute ('1 oct/min', "
                         "a logarithmic sweep) or Hz per second ('0.5 Hz/s', a linear one)")
    number = float(m.group(1)) / (60.0 if m.group(3) == "min" else 1.0)
    if not number > 0:
        raise ValueError(f"{value!r} is out of range: must be above 0")
    return number, "log" if m.group(2) == "oct" else "linear"


_PHASE = re.compile(r"\s*([-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+))\s*(deg|rad)\s*")


def _phase(value: Any) -> float:
    m = _PHASE.fullmatch(value) if isinstance(value, str) else None
    if m is None:
        raise ValueError(f"{value!r} is not a phase: write it in degrees ('-90 deg') or "
                         "radians ('-1.571 rad')")
    v = float(m.group(1))
    v = math.radians(v) if m.group(2) == "deg" else v
    if not -2 * math.pi <= v <= 2 * math.pi:
        raise ValueError(f"{value!r} is out of range: allowed from -360 deg to 360 deg")
    return v


#: A phase angle, stored in radians.
Phase = Annotated[float, BeforeValidator(_phase)]
#: A sweep rate: (octaves per second, "log") or (Hz per second, "linear").
SweepRate = Annotated[tuple[float, str], BeforeValidator(_sweep_rate)]
#: An excitation level: (value in N or m/s^2, "force" or "acceleration").
Level = Annotated[tuple[float, str], BeforeValidator(_level)]
Frequency = Q("frequency", unit="Hz", ge=MIN_FREQUENCY_HZ, le=MAX_FREQUENCY_HZ)
Seconds = Q("time", unit="s", ge=0, le=MAX_STEP_S)
