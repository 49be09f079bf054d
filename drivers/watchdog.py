"""The DAQmx hardware watchdog: a device timer that sets the analog output to 0 V by itself when
the host stops writing (a hung, stopped or killed process), where the device has one.

The backend kicks it at every drive block; its timeout is the rig file's ``daq.watchdog``. A
device without the feature raises :class:`WatchdogUnsupportedError` when it is configured, and the
run says it lacks that protection (the software stop paths and the supervisor remain).
"""

from __future__ import annotations

import contextlib


class WatchdogUnsupportedError(Exception):
    """The device has no watchdog timer for its analog output."""


class HardwareWatchdog:
    def __init__(self, daqmx, device: str, ao_physical: str, timeout_s: float) -> None:
        system = getattr(daqmx, "system", None)
        types = getattr(daqmx, "types", None)
        if system is None or types is None or not hasattr(system, "WatchdogTask"):
            raise WatchdogUnsupportedError("this nidaqmx has no watchdog tasks")
        try:
            self._task = system.WatchdogTask(device, timeout=timeout_s)
        except daqmx.errors.DaqError as exc:
            raise WatchdogUnsupportedError(f"no hardware watchdog on {device}: {exc}") from None
        try:
            self._task.cfg_watchdog_ao_expir_states([types.AOExpirationState(
                physical_channel=ao_physical, expiration_state=0.0,
                output_type=daqmx.constants.WatchdogAOExpirState.VOLTAGE)])
        except daqmx.errors.DaqError as exc:
            self.close()
            raise WatchdogUnsupportedError(f"{ao_physical} has no watchdog expiration state: "
                                      f"{exc}") from None

    def start(self) -> None:
        """Arm the timer: from now on the host must write within the timeout."""
        self._task.start()

    def kick(self) -> None:
        """The host is alive: restart the timer."""
        self._task.reset_timer()

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self._task.stop()
        with contextlib.suppress(Exception):
            self._task.close()
