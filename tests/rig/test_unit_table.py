"""The table of common units (``rig.files.unit_table``) against pint itself: every entry is
pint's answer, texts read through the table and through pint agree, errors included, and the
shipped protocols and rig files are read without loading pint."""

from __future__ import annotations

import random
import subprocess
import sys
from pathlib import Path

import pytest

import rig.files.units as units
from rig.files.unit_table import KNOWN
from rig.files.units import DIMENSIONS, QuantityError, parse_quantity

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("src", sorted(KNOWN))
def test_an_entry_is_pints_own_answer(src):
    ureg = units.registry()
    dim, scale = KNOWN[src]
    unit = ureg.parse_units(src) if src else ureg.dimensionless
    one = ureg.Quantity(1.0, unit)
    assert units._dimension_of(one) == dim
    assert one.unitless == (src == "")
    si = DIMENSIONS[dim]
    rng = random.Random(src)
    for x in [1.0, 30.4, 42.1, 0.95, -7.5e-3] + [rng.uniform(-1e4, 1e4) for _ in range(50)]:
        # pint's value of x in the unit, to the last bit
        assert float(ureg.Quantity(x, unit).to(si).magnitude) == x * scale, (src, x)


TEXTS = [("16 Hz", "frequency"), ("0.003Hz", "frequency"), ("30.4 mN", "force"),
         ("0.5 g", "acceleration"), ("0.5g", "force", "acceleration"),
         ("30 mN", "force", "acceleration"), ("2 mg_n", "acceleration"), ("32.5 g", "mass"),
         ("100 mV/g", "sensitivity_accel"), ("0.01 g^2/Hz", "acceleration_psd"),
         ("42.1 kN/m", "stiffness"), ("180 GPa", "pressure"), ("125 mm/s/V",
                                                             "velocity_per_voltage"),
         ("0.95", "dimensionless"), ("5 Hz", "force"), ("5", "force"), ("1e999 mN", "force"),
         ("5 mN", "frequency", "time"), ("2 mV/(mm/s)", "sensitivity_velocity")]


def _read(text, expected):
    try:
        return parse_quantity(text, *expected)
    except QuantityError as exc:
        return f"error: {exc}"


def test_a_text_reads_the_same_through_the_table_and_through_pint(monkeypatch):
    through_table = [_read(t, e) for t, *e in TEXTS]
    assert sum(isinstance(r, str) for r in through_table) == 4  # the errors are compared too
    units._parse_text.cache_clear()
    monkeypatch.setattr(units, "KNOWN", {})
    try:
        through_pint = [_read(t, e) for t, *e in TEXTS]
    finally:
        units._parse_text.cache_clear()
    assert through_table == through_pint


def test_the_shipped_files_are_read_without_pint():
    script = ("import glob, sys\nfrom rig.files.protocol import load_protocol\n"
              "from rig.files.config import load_rig\n"
              "for p in sorted(glob.glob('protocols/*.yaml')): load_protocol(p)\n"
              "for p in sorted(glob.glob('protocols/rigs/*.yaml')): load_rig(p)\n"
              "print(len(glob.glob('protocols/*.yaml')), 'pint' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    count, loaded = out.stdout.split()
    assert int(count) > 30 and loaded == "False", out.stdout
