"""A sine test's profile: the base motion's amplitude against frequency as a specification
writes it, pieces each at a constant peak displacement, velocity or acceleration (5-9 Hz at
3.5 mm, 9-200 Hz at 1 g). Pure, no I/O; SI units (m, m/s, m/s^2, Hz).

The controller holds the base acceleration, so each piece is its acceleration at ``f``:
``d (2 pi f)^2``, ``v (2 pi f)`` or ``a``. Where two neighbouring pieces hold different
quantities and the specification gives no breakpoint, they meet where their accelerations are
equal, the crossover frequency of the closed forms::

    displacement d to acceleration a:  f = sqrt(a / d) / (2 pi)
    displacement d to velocity v:      f = v / (2 pi d)
    velocity v to acceleration a:      f = a / (2 pi v)

A piece may also end at a given frequency (``until``), which a piece of the same quantity
needs (a step in level there), and have its own alarm and abort bands.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from drivers.base import STANDARD_GRAVITY

QUANTITIES = ("displacement", "velocity", "acceleration")


@dataclass(frozen=True)
class ProfilePiece:
    quantity: str  # one of QUANTITIES
    value: float  # peak, SI
    f_lo: float
    f_hi: float
    #: this piece's alarm and abort bands (dB); nan: the protocol's
    alarm_db: float = math.nan
    abort_db: float = math.nan

    def bands(self, alarm_db: float, abort_db: float) -> tuple[float, float]:
        """(alarm, abort) bands over this piece, the protocol's where it gives none."""
        return (alarm_db if math.isnan(self.alarm_db) else self.alarm_db,
                abort_db if math.isnan(self.abort_db) else self.abort_db)

    def acceleration(self, f):
        """The base acceleration amplitude (m/s^2) this piece asks for at ``f`` (Hz)."""
        w = 2 * math.pi * f
        return self.value * w * w if self.quantity == "displacement" else \
            self.value * w if self.quantity == "velocity" else self.value + 0.0 * f


def crossover(q1: str, v1: float, q2: str, v2: float) -> float:
    """Where a piece holding ``v1`` of ``q1`` meets one holding ``v2`` of ``q2`` (Hz): where
    their accelerations are equal (module docstring); nan for the same quantity."""
    order = QUANTITIES.index(q2) - QUANTITIES.index(q1)
    if order == 0:
        return math.nan
    if order < 0:
        q1, v1, q2, v2 = q2, v2, q1, v1
    if (q1, q2) == ("displacement", "acceleration"):
        return math.sqrt(v2 / v1) / (2 * math.pi)
    if (q1, q2) == ("displacement", "velocity"):
        return v2 / (2 * math.pi * v1)
    return v2 / (2 * math.pi * v1)  # velocity to acceleration


@dataclass(frozen=True)
class SineProfile:
    pieces: tuple[ProfilePiece, ...]

    @classmethod
    def of(cls, entries: list[tuple], f_lo: float, f_hi: float) -> SineProfile:
        """The profile from ``entries`` (quantity, value, until Hz or None[, alarm dB, abort
        dB]) in rising frequency across ``f_lo .. f_hi``; ValueError naming the entry
        (``profile[k]``) if a breakpoint cannot be placed."""
        if not entries:
            raise ValueError("a profile needs at least one piece")
        ends = []
        for k, (q, v, until, *_) in enumerate(entries):
            if q not in QUANTITIES or not v > 0:
                raise ValueError(f"profile[{k}]: a displacement, velocity or acceleration "
                                 "above 0")
            if k == len(entries) - 1:
                if until is not None and abs(until - f_hi) > 1e-9 * f_hi:
                    raise ValueError(f"profile[{k}]: the last piece ends where the sweep does "
                                     f"({f_hi:g} Hz), not at {until:g} Hz")
                ends.append(f_hi)
                continue
            if until is None:
                nq, nv = entries[k + 1][:2]
                until = crossover(q, v, nq, nv)
                if math.isnan(until):
                    raise ValueError(f"profile[{k}]: two pieces of {q} meet at no crossover; "
                                     f"give this one's end ('until')")
            start = ends[-1] if ends else f_lo
            if not start < until < f_hi:
                raise ValueError(f"profile[{k}]: it ends at {until:.4g} Hz, outside "
                                 f"{start:.4g}-{f_hi:.4g} Hz (the crossover with the next "
                                 f"piece falls there)")
            ends.append(until)
        pieces, start = [], f_lo
        for (q, v, _, *bands), end in zip(entries, ends, strict=True):
            alarm, abort = (list(bands) + [None, None])[:2]
            pieces.append(ProfilePiece(q, v, start, end,
                                       math.nan if alarm is None else alarm,
                                       math.nan if abort is None else abort))
            start = end
        return cls(tuple(pieces))

    @classmethod
    def from_fields(cls, fields: dict) -> SineProfile:
        return cls(tuple(ProfilePiece(**p) for p in fields["pieces"]))

    @property
    def crossovers(self) -> tuple[float, ...]:
        return tuple(p.f_hi for p in self.pieces[:-1])

    def piece(self, f: float) -> ProfilePiece:
        for p in self.pieces:
            if f <= p.f_hi:
                return p
        return self.pieces[-1]

    def acceleration(self, f: float) -> float:
        """The base acceleration amplitude (m/s^2) the profile asks for at ``f`` (Hz)."""
        return float(self.piece(f).acceleration(f))

    def describe(self) -> str:
        unit = {"displacement": (1e3, "mm"), "velocity": (1e3, "mm/s"),
                "acceleration": (1 / STANDARD_GRAVITY, "g")}
        return ", ".join(f"{p.f_lo:.4g}-{p.f_hi:.4g} Hz {p.value * unit[p.quantity][0]:.4g} "
                         f"{unit[p.quantity][1]}" for p in self.pieces)
