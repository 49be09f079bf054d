"""The units people write most, with pint's own answers, so that reading them needs no pint.

Importing pint and building its registry takes about 0.17 s, a third of ``rig check``'s start,
for the two dozen units a protocol and its rig file use. Each entry here is one unit expression
as :func:`rig.files.units.parse_quantity` hands it to pint (a lone ``g`` already made ``g_n``
where an acceleration is meant), with the dimension pint finds for it and its scale to that
dimension's SI unit: the quantity is ``number * scale``. A unit not listed is read by pint, as
every unit was before; an entry is never a different answer from pint's.
``tests/rig/test_unit_table.py`` asks pint for every entry (its dimension, its scale, and the
value of many numbers in it, which must be pint's to the last bit) and checks that the shipped
protocols and rig files are read without loading pint.
"""

from __future__ import annotations

#: unit expression -> (dimension, scale to the dimension's SI unit); "" is a bare number
KNOWN: dict[str, tuple[str, float]] = {
    "": ("dimensionless", 1.0),
    # frequency, time
    "Hz": ("frequency", 1.0),
    "mHz": ("frequency", 1e-3),
    "kHz": ("frequency", 1e3),
    "s": ("time", 1.0),
    "ms": ("time", 1e-3),
    "us": ("time", 1e-6),
    "min": ("time", 60.0),
    # force, mass
    "N": ("force", 1.0),
    "mN": ("force", 1e-3),
    "uN": ("force", 1e-6),
    "kN": ("force", 1e3),
    "kg": ("mass", 1.0),
    "g": ("mass", 1e-3),
    "mg": ("mass", 1e-6),
    # motion
    "g_n": ("acceleration", 9.80665),
    "mg_n": ("acceleration", 0.00980665),
    "m/s^2": ("acceleration", 1.0),
    "mm/s^2": ("acceleration", 1e-3),
    "m": ("length", 1.0),
    "mm": ("length", 1e-3),
    "um": ("length", 1e-6),
    "nm": ("length", 1e-9),
    "cm": ("length", 1e-2),
    "m/s": ("velocity", 1.0),
    "mm/s": ("velocity", 1e-3),
    "um/s": ("velocity", 1e-6),
    "g_n^2/Hz": ("acceleration_psd", 96.17038422249999),
    "m^2/s^4/Hz": ("acceleration_psd", 1.0),
    # the specimen
    "N/m": ("stiffness", 1.0),
    "kN/m": ("stiffness", 1e3),
    "N/mm": ("stiffness", 1e3),
    "MN/m": ("stiffness", 1e6),
    "kg/m^3": ("density", 1.0),
    "Pa": ("pressure", 1.0),
    "MPa": ("pressure", 1e6),
    "GPa": ("pressure", 1e9),
    # electrical and the sensors
    "V": ("voltage", 1.0),
    "mV": ("voltage", 1e-3),
    "A": ("current", 1.0),
    "mA": ("current", 1e-3),
    "mV/g_n": ("sensitivity_accel", 0.00010197162129779284),
    "V/g_n": ("sensitivity_accel", 0.10197162129779283),
    "V/(m/s^2)": ("sensitivity_accel", 1.0),
    "mV/(m/s^2)": ("sensitivity_accel", 1e-3),
    "mV/(mm/s)": ("sensitivity_velocity", 1.0),
    "V/(m/s)": ("sensitivity_velocity", 1.0),
    "V/mm": ("sensitivity_length", 1e3),
    "V/m": ("sensitivity_length", 1.0),
    "mV/N": ("sensitivity_force", 1e-3),
    "V/N": ("sensitivity_force", 1.0),
    "N/V": ("force_per_voltage", 1.0),
    "mm/s/V": ("velocity_per_voltage", 1e-3),
    "m/s/V": ("velocity_per_voltage", 1.0),
    "um/V": ("length_per_voltage", 1e-6),
    "mm/V": ("length_per_voltage", 1e-3),
}
