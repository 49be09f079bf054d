"""The Polytec OFV-3001 S vibrometer controller over RS-232 (pyvisa).

Serial 9600 baud, 8 data bits, no parity, 1 stop bit, LF-terminated. The controller ignores
invalid settings silently, and set commands answer only while echo is on: so echo is switched
off, and every setting is read back and compared; one that did not take raises
:class:`SettingNotTaken`. After a range change the decoder needs about 2 s to settle.

The driver only encodes commands; the transport is a pyvisa message-based resource (a real
serial port, a pyvisa-sim device, or a transcript in the tests).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

from drivers.base import DeviceError

# Range numbers of the OFV-3001 S command set: velocity decoders in mm/s/V, the OVD-10
# displacement decoder in um/V.
VELOCITY_RANGES = {
    "OVD-01": {1: 5, 5: 1, 25: 2, 125: 3, 1000: 4},
    "OVD-02": {5: 6, 25: 7, 125: 8, 1000: 9},
}
DISPLACEMENT_RANGES = {20: 3, 80: 4, 320: 5, 1280: 6, 5120: 7}
VELOCITY_OUTPUT_V = 10.0  # +-10 V at full scale
DISPLACEMENT_OUTPUT_V = 8.0
SETTLE_S = 2.0


class PolytecError(DeviceError):
    """The vibrometer controller misbehaved (no answer, an answer that is not a number)."""


class SettingNotTaken(PolytecError):  # noqa: N818 - says what happened
    """A setting was sent and the controller reads back something else."""


@dataclass(frozen=True)
class Ranges:
    velocity_mm_s_per_v: float
    displacement_um_per_v: float

    @property
    def velocity_scale(self) -> float:
        """m/s per V."""
        return self.velocity_mm_s_per_v * 1e-3

    @property
    def displacement_scale(self) -> float:
        """m per V."""
        return self.displacement_um_per_v * 1e-6

    @property
    def velocity_full_scale(self) -> float:
        return VELOCITY_OUTPUT_V * self.velocity_scale


#: How long a query waits for the controller's answer, ms (it answers within tens of ms).
TIMEOUT_MS = 2000


def configure_serial(resource) -> None:
    """9600 8N1, LF on both directions, a timeout (set where the transport has these
    attributes)."""
    for name, value in (("baud_rate", 9600), ("data_bits", 8), ("read_termination", "\n"),
                        ("write_termination", "\n"), ("timeout", TIMEOUT_MS)):
        if hasattr(resource, name):
            setattr(resource, name, value)
    try:
        from pyvisa import constants

        if hasattr(resource, "parity"):
            resource.parity = constants.Parity.none
        if hasattr(resource, "stop_bits"):
            resource.stop_bits = constants.StopBits.one
    except ImportError:  # pragma: no cover - pyvisa is a dependency
        pass


def _discard_input(resource) -> None:
    """Empty the receive buffer, where the transport can."""
    flush = getattr(resource, "flush", None)
    if flush is None:
        return
    try:
        from pyvisa import constants

        flush(constants.BufferOperation.discard_read_buffer)
    except Exception:  # noqa: BLE001 - a transport without buffers has nothing to discard
        pass


class Ofv3001:
    """Driver of the OFV-3001 S controller.

    Parameters
    ----------
    resource : an open pyvisa message-based resource (``write``, ``query``)
    decoder : the velocity decoder fitted, ``"OVD-01"`` or ``"OVD-02"``
    sleep : how to wait for the decoder to settle after a range change (tests pass a no-op)
    """

    def __init__(self, resource, *, decoder: str = "OVD-01",
                 sleep: Callable[[float], None] = time.sleep, settle_s: float = SETTLE_S):
        if decoder not in VELOCITY_RANGES:
            raise ValueError(f"decoder must be one of {sorted(VELOCITY_RANGES)}, got {decoder!r}")
        self.res = resource
        self.decoder = decoder
        self._sleep = sleep
        self._settle = settle_s

    @classmethod
    def open(cls, resource_name: str, *, resource_manager=None, visa_backend: str = "",
             **kw) -> Ofv3001:
        """Open the controller through ``resource_manager``, or a new one on ``visa_backend``
        ("@py": pyvisa-py; "": NI-VISA)."""
        import pyvisa

        rm = resource_manager or pyvisa.ResourceManager(visa_backend)
        res = rm.open_resource(resource_name)
        try:
            configure_serial(res)
            dev = cls(res, **kw)
            dev.echo(False)
            _discard_input(res)  # what the echo of ECHOOFF left behind
        except BaseException:
            res.close()
            raise
        return dev

    def close(self) -> None:
        """Release the serial port (every path: see ``rig.session.hardware``)."""
        self.res.close()

    def __enter__(self) -> Ofv3001:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ---- low level ---------------------------------------------------------------------------

    def _query_int(self, command: str) -> int:
        answer = self.res.query(command).strip()
        try:
            return int(answer)
        except ValueError:
            raise PolytecError(f"{command} answered {answer!r}, not a number") from None

    def _set(self, command: str, value: int, readback: str) -> None:
        self.res.write(f"{command}{value}")
        got = self._query_int(readback)
        if got != value:
            raise SettingNotTaken(f"{command}{value} did not take: the controller reads back "
                                  f"{got} (an invalid setting is ignored silently)")

    # ---- commands ----------------------------------------------------------------------------

    def echo(self, on: bool) -> None:
        self.res.write("ECHOON" if on else "ECHOOFF")

    def remote(self) -> None:
        self.res.write("REN")

    def local(self) -> None:
        self.res.write("GTL")

    def lockout(self) -> None:
        self.res.write("LLO")

    def reset_displacement(self) -> None:
        """Zero the fringe counter (do it with the beam at rest)."""
        self.res.write("RES")

    def overrange(self) -> bool:
        return self._query_int("OVR") == 1

    def signal_level(self) -> int:
        return self._query_int("LEV")

    def tracking_filter(self) -> int:
        return self._query_int("TRACK?")

    def set_tracking_filter(self, setting: int) -> None:
        self._set("TRACK", setting, "TRACK?")

    # ---- ranges ------------------------------------------------------------------------------

    def _read_range(self, command: str, table: dict, decoder: str) -> float:
        """The range now set, in the decoder's unit, from its range number."""
        n = self._query_int(f"{command}?")
        by_number = {v: k for k, v in table.items()}
        if n not in by_number:
            raise PolytecError(f"{command}? reads range {n}, not a range of the {decoder}")
        return float(by_number[n])

    def _set_range(self, command: str, table: dict, decoder: str, value: float,
                   unit: str) -> None:
        """Validate before any I/O, send, read back, and wait for the decoder to settle."""
        key = round(value, 6)
        if key not in table:
            raise ValueError(f"{value:g} {unit} is not a range of the {decoder}; allowed: "
                             f"{', '.join(f'{k:g}' for k in sorted(table))}")
        self._set(command, table[key], f"{command}?")
        self._sleep(self._settle)

    def velocity_range(self) -> float:
        """The velocity range now set, mm/s/V."""
        return self._read_range("VELO", VELOCITY_RANGES[self.decoder], self.decoder)

    def set_velocity_range(self, mm_s_per_v: float) -> None:
        self._set_range("VELO", VELOCITY_RANGES[self.decoder], self.decoder, mm_s_per_v,
                        "mm/s/V")

    def displacement_range(self) -> float:
        """The displacement range now set, um/V."""
        return self._read_range("AMPL", DISPLACEMENT_RANGES, "OVD-10")

    def set_displacement_range(self, um_per_v: float) -> None:
        self._set_range("AMPL", DISPLACEMENT_RANGES, "OVD-10", um_per_v, "um/V")

    def ranges(self) -> Ranges:
        """The ranges actually set (what the rig's scaling and the log must use)."""
        return Ranges(self.velocity_range(), self.displacement_range())

    def identify(self) -> str:
        r = self.ranges()
        return (f"Polytec OFV-3001 S, {self.decoder} at {r.velocity_mm_s_per_v:g} mm/s/V, OVD-10 "
                f"at {r.displacement_um_per_v:g} um/V")

    def configure(self, velocity_mm_s_per_v: float, displacement_um_per_v: float) -> Ranges:
        """Set both ranges from the rig file, remote control on; returns what reads back."""
        self.remote()
        self.set_velocity_range(velocity_mm_s_per_v)
        self.set_displacement_range(displacement_um_per_v)
        return self.ranges()

    def auto_range(self, peak_velocity: Callable[[], float], *, margin: float = 1.5,
                   max_steps: int = 8) -> float:
        """Choose the finest velocity range that holds the signal with ``margin``.

        ``peak_velocity()`` measures the peak velocity (m/s) at the current range (from the
        DAQ). Goes up while the controller reports overrange or the peak exceeds
        full scale / margin; down while the next finer range would still hold it.
        """
        ranges = sorted(VELOCITY_RANGES[self.decoder])
        current = self.velocity_range()
        for _ in range(max_steps):
            i = ranges.index(current)
            peak = peak_velocity()
            fs = VELOCITY_OUTPUT_V * current * 1e-3
            if self.overrange() or peak * margin > fs:
                if i + 1 == len(ranges):
                    raise PolytecError(f"overrange even at {current:g} mm/s/V")
                current = ranges[i + 1]
            elif i > 0 and peak * margin < VELOCITY_OUTPUT_V * ranges[i - 1] * 1e-3:
                current = ranges[i - 1]
            else:
                return current
            self.set_velocity_range(current)
        return current
