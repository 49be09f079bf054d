"""Quantities as people write them."""

import subprocess
import sys

import pytest

from rig.files.units import QuantityError, parse_quantity, parse_range


@pytest.mark.parametrize(
    ("text", "dims", "value", "dim"),
    [
        ("16 Hz", ("frequency",), 16.0, "frequency"),
        ("0.003Hz", ("frequency",), 0.003, "frequency"),
        ("30.4 mN", ("force",), 30.4e-3, "force"),
        ("0.5 g", ("acceleration",), 0.5 * 9.80665, "acceleration"),
        ("0.5g", ("force", "acceleration"), 0.5 * 9.80665, "acceleration"),
        ("30 mN", ("force", "acceleration"), 0.03, "force"),
        ("2 m/s^2", ("acceleration",), 2.0, "acceleration"),
        ("42.1 kN/m", ("stiffness",), 42100.0, "stiffness"),
        ("0.26 mm", ("length",), 0.26e-3, "length"),
        ("1500 mm/s", ("velocity",), 1.5, "velocity"),
        ("100 mV/g", ("sensitivity_accel",), 0.1 / 9.80665, "sensitivity_accel"),
        ("6 dB/s", ("rate",), 6.0, "rate"),
        (0.95, ("dimensionless",), 0.95, "dimensionless"),
        ("2 mA", ("current",), 2e-3, "current"),
    ],
)
def test_parse(text, dims, value, dim):
    q = parse_quantity(text, *dims)
    assert q.value == pytest.approx(value, rel=1e-12)
    assert q.dimension == dim


@pytest.mark.parametrize(
    ("text", "dims", "message"),
    [
        ("16", ("frequency",), "no unit"),
        (16, ("frequency",), "no unit"),
        ("16 mN", ("frequency",), "is a force; expected frequency"),
        ("sixteen Hz", ("frequency",), "cannot read"),
        ("", ("frequency",), "expected a quantity"),
        (True, ("dimensionless",), "expected a quantity"),
        ("0.5 g", ("force",), "is a mass"),
    ],
)
def test_parse_errors(text, dims, message):
    with pytest.raises(QuantityError, match=message):
        parse_quantity(text, *dims)


def test_range():
    a, b, n = parse_range("0mN:40mN:401", "force")
    assert (a.value, b.value, n) == (0.0, 0.04, 401)
    with pytest.raises(QuantityError, match="START:STOP:COUNT"):
        parse_range("0mN:40mN", "force")


@pytest.mark.parametrize("text", ["0.5 G", "50 mg", "1 G"])
def test_shouted_g_and_milligram_in_an_acceleration_get_a_hint(text):
    with pytest.raises(QuantityError, match="did you mean g"):
        parse_quantity(text, "force", "acceleration")


def test_milli_g_can_be_written_and_grams_stay_grams():
    assert parse_quantity("2 mg_n", "acceleration").value == pytest.approx(2e-3 * 9.80665)
    assert parse_quantity("32.5 g", "mass").value == pytest.approx(0.0325)
    assert parse_quantity("50 mg", "mass").value == pytest.approx(50e-6)


def test_pint_is_loaded_without_dask_and_dask_still_loads_after_it():
    """rig.files.units keeps pint from importing dask (0.1 s of every command's start); a campaign
    imports dask afterwards, in the same process, and pint still reads units."""
    script = ("import sys\nimport rig.files.units as u\nureg = u.registry()\n"
              "before = 'dask' in sys.modules\n"
              "import dask, distributed\nimport pint.compat\n"
              "print(before, pint.compat.HAS_DASK, ureg('16 Hz').to('1/s').magnitude)")
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         timeout=60, check=True)
    assert out.stdout.split() == ["False", "False", "16.0"], out.stdout + out.stderr
