"""The NI-DAQmx backend, registered as ``nidaq:<device>``.

One AI task with the channels of the request, in its order: IEPE accelerometers (sensitivity
and excitation current from the rig file, AC coupling: the library's defaults of 1000 mV/g and
4 mA are wrong for this rig) and voltage channels (the vibrometer's outputs, scaled by the
decoder ranges); one non-regenerative AO task for the drive. AO is synchronised to
AI: armed on the AI start trigger (``start_trigger``) or clocked by the AI sample clock
(``shared_clock``). The rate the hardware really runs at is read back from the AI task and
used everywhere; a coerced rate gives a warning. DAQmx errors become the project's exceptions
with their codes kept. ``stop()`` brings the output to 0 V and releases the tasks on every path.

``nidaqmx`` is imported lazily: importing this module, listing backends and running the
simulator work on a machine without NI's driver, and asking for ``nidaq:`` there gives one
clear :class:`~drivers.base.DeviceNotFoundError`.
"""

from __future__ import annotations

import contextlib
import time
import types
import warnings
from collections.abc import Callable

import numpy as np

from drivers.base import (
    FLAG_FAULT,
    FLAG_OVERRANGE,
    STANDARD_GRAVITY,
    BackendInfo,
    BackendRequest,
    BackendSpec,
    BackendSpecError,
    Block,
    ChannelInfo,
    DeviceError,
    DeviceNotFoundError,
    Role,
)
from drivers.daq_errors import INPUT_ERRORS, translate
from drivers.drive_check import check_drive
from drivers.watchdog import HardwareWatchdog, WatchdogUnsupportedError


def load_daqmx() -> types.SimpleNamespace:
    """The parts of the nidaqmx package the backend uses (importable without NI's driver)."""
    try:
        import nidaqmx
        from nidaqmx import constants, errors, stream_readers, stream_writers
    except ImportError as exc:  # pragma: no cover - nidaqmx is a dependency
        raise DeviceNotFoundError(f"the nidaqmx package is not installed: {exc}") from None
    return types.SimpleNamespace(Task=nidaqmx.Task, constants=constants, errors=errors,
                                 stream_readers=stream_readers, stream_writers=stream_writers,
                                 system=getattr(nidaqmx, "system", None),
                                 types=getattr(nidaqmx, "types", None))


class DaqBackend:
    """NI-DAQmx rig. Build it with :meth:`from_spec` (``nidaq:cDAQ1``).

    Parameters
    ----------
    device : DAQmx device (or cDAQ chassis) name, for the trigger and clock terminals
    request : channels, rates and ranges from the rig file
    daqmx : the nidaqmx namespace (tests pass a fake of its task layer)
    sync : "start_trigger" or "shared_clock"
    buffer_s : input and output buffer length, s
    watchdog_s : if > 0, a DAQmx watchdog task (where the device has one) sets the output to
        0 V by itself when the host has not written for this long (a hung or dead process)
    """

    def __init__(self, device: str, request: BackendRequest, *, daqmx=None,
                 sync: str = "start_trigger", buffer_s: float = 10.0, watchdog_s: float = 0.0,
                 warn: Callable[[str], None] | None = None) -> None:
        self.device = device
        self.request = request
        self.daqmx = daqmx or load_daqmx()
        self.sync = sync
        self._warn = warn or (lambda m: warnings.warn(m, stacklevel=3))
        self._ai = None
        self._ao = None
        self._reader = None
        self._writer = None
        self._stopped = False
        self._watchdog_s = watchdog_s
        self.watchdog: HardwareWatchdog | None = None
        self._started = False
        self._read = 0
        self._written = 0
        self._buf = None
        self._monitor = None  # drivers.signal_monitor.SignalMonitor, during a run
        if sync not in ("start_trigger", "shared_clock"):
            raise BackendSpecError(f"sync must be start_trigger or shared_clock, got {sync!r}")
        if not request.channels:
            raise BackendSpecError("the NI-DAQmx backend needs the rig file's input channels")
        for chan in request.channels:
            if chan.kind not in ("iepe_accelerometer", "voltage"):
                raise BackendSpecError(f"channel {chan.name!r}: kind {chan.kind!r} is not one "
                                       "of iepe_accelerometer, voltage")
        try:
            self._configure(buffer_s)
        except BaseException as exc:
            self._release()
            raise translate(exc, f"configuring {device}", self.daqmx) from None

    @classmethod
    def from_spec(cls, spec: BackendSpec, request: BackendRequest) -> DaqBackend:
        device = spec.target or str(request.extras.get("device", ""))
        if not device:
            raise BackendSpecError("give the device: nidaq:<device>, e.g. nidaq:cDAQ1")
        opts = dict(spec.options)
        sync = opts.pop("sync", str(request.extras.get("sync", "start_trigger")))
        buffer_s = float(opts.pop("buffer", request.extras.get("buffer_s", 10.0)))
        watchdog_s = float(opts.pop("watchdog", request.extras.get("watchdog_s", 0.0)))
        if opts:
            raise BackendSpecError(f"unknown option(s) for nidaq: {', '.join(sorted(opts))}; "
                                   "known: sync, buffer, watchdog")
        return cls(device, request, sync=sync, buffer_s=buffer_s, watchdog_s=watchdog_s)

    # ---- configuration -----------------------------------------------------------------------

    def _configure(self, buffer_s: float) -> None:
        c = self.daqmx.constants
        req = self.request
        ai = self.daqmx.Task()
        self._ai = ai
        for chan in req.channels:
            if chan.kind == "iepe_accelerometer":
                # IEPE accelerometer: sensitivity and excitation set explicitly
                ch = ai.ai_channels.add_ai_accel_chan(
                    chan.physical, min_val=-chan.full_scale, max_val=chan.full_scale,
                    units=c.AccelUnits.METERS_PER_SECOND_SQUARED,
                    sensitivity=chan.sensitivity * STANDARD_GRAVITY * 1e3,
                    sensitivity_units=c.AccelSensitivityUnits.MILLIVOLTS_PER_G,
                    current_excit_source=(c.ExcitationSource.INTERNAL
                                          if chan.excitation_current_a > 0
                                          else c.ExcitationSource.NONE),
                    current_excit_val=chan.excitation_current_a,
                )
            else:
                ch = ai.ai_channels.add_ai_voltage_chan(chan.physical, min_val=-req.ai_range_v,
                                                        max_val=req.ai_range_v)
            ch.ai_coupling = c.Coupling.AC if chan.ac_coupling_hz > 0 else c.Coupling.DC
        samps = max(int(buffer_s * req.sample_rate_hz), 4 * req.block_size)
        ai.timing.cfg_samp_clk_timing(req.sample_rate_hz,
                                      sample_mode=c.AcquisitionType.CONTINUOUS,
                                      samps_per_chan=samps)
        rate = float(ai.timing.samp_clk_rate)
        if abs(rate - req.sample_rate_hz) > 1e-9 * req.sample_rate_hz:
            self._warn(f"{self.device}: the sample rate {req.sample_rate_hz:g} S/s is coerced "
                       f"to {rate:.6g} S/s by the hardware; everything uses {rate:.6g} S/s")
        ao = self.daqmx.Task()
        self._ao = ao
        ao.ao_channels.add_ao_voltage_chan(req.ao_physical, min_val=-req.ao_range_v,
                                           max_val=req.ao_range_v)
        if self.sync == "shared_clock":
            ao.timing.cfg_samp_clk_timing(rate, source=f"/{self.device}/ai/SampleClock",
                                          sample_mode=c.AcquisitionType.CONTINUOUS,
                                          samps_per_chan=samps)
        else:
            ao.timing.cfg_samp_clk_timing(rate, sample_mode=c.AcquisitionType.CONTINUOUS,
                                          samps_per_chan=samps)
            ao.triggers.start_trigger.cfg_dig_edge_start_trig(f"/{self.device}/ai/StartTrigger")
        ao.out_stream.regen_mode = c.RegenerationMode.DONT_ALLOW_REGENERATION
        ao_rate = float(ao.timing.samp_clk_rate)
        if abs(ao_rate - rate) > 1e-9 * rate:
            raise BackendSpecError(f"{self.device}: the output runs at {ao_rate:.6g} S/s and the "
                                   f"inputs at {rate:.6g} S/s: drive and measurement would drift "
                                   "apart (choose a rate both modules can do)")
        self._flags_supported = self._query_flags(ai.in_stream)
        self._reader = self.daqmx.stream_readers.AnalogMultiChannelReader(ai.in_stream)
        self._writer = self.daqmx.stream_writers.AnalogSingleChannelWriter(ao.out_stream)
        # accelerometer channels come scaled by DAQmx; voltage channels are scaled here
        self._scale = np.array([1.0 if ch.kind == "iepe_accelerometer" else 1.0 / ch.sensitivity
                                for ch in req.channels])
        self._fs = np.array([ch.full_scale for ch in req.channels])
        self.info = BackendInfo(
            sample_rate_hz=rate, requested_rate_hz=req.sample_rate_hz,
            # resolution 0: DAQmx delivers calibrated, scaled floats, not whole ADC codes, so a
            # log stores them as float64 (lossless) rather than as integer codes
            channels=tuple(ChannelInfo(ch.name, ch.unit, ch.full_scale, 0.0, ch.role,
                                       ch.ac_coupling_hz) for ch in req.channels),
            ao_range_v=req.ao_range_v,
            # the AO-to-AI delay is the rig file's calibrated value (delta-sigma filters delay
            # the inputs by tens of samples): the controller aligns drive and measurement by it
            ai_latency_samples=req.ai_latency_samples,
            description=f"NI-DAQmx {self.device} ({self.sync})",
            vibrometer_frame=req.vibrometer_frame,
            settings={"device": self.device, "sync": self.sync, "buffer_samples": samps,
                      "hardware_watchdog": self._arm_watchdog(),
                      "overload_flags": "overload" in self._flags_supported,
                      "open_channel_flags": "open" in self._flags_supported},
        )

    # ---- the contract ------------------------------------------------------------------------

    @property
    def drive_queued(self) -> int:
        return self._written - self._read

    def start(self, first_block: np.ndarray) -> None:
        if self._started or self._stopped:
            raise DeviceError("backend already started (or stopped): open a new one")
        self._write_checked(first_block)
        try:
            if self.watchdog is not None:
                self.watchdog.start()
            self._ao.start()  # armed: it waits for the AI start trigger or sample clock
            self._ai.start()
        except BaseException as exc:
            self._fail_safe()
            raise translate(exc, "starting the tasks", self.daqmx) from None
        self._started = True

    def write(self, drive: np.ndarray) -> None:
        if not self._started or self._stopped:
            raise DeviceError("backend not running")
        self._write_checked(drive)

    def read(self, n: int, timeout: float = 10.0) -> Block:
        if not self._started or self._stopped:
            raise DeviceError("backend not running")
        if self._ai is None:
            raise DeviceError("the inputs stopped with an error: nothing more can be read")
        chans = len(self.request.channels)
        if self._buf is None or self._buf.shape[1] != n:
            self._buf = np.empty((chans, n))
        try:
            self._reader.read_many_sample(self._buf, number_of_samples_per_channel=n,
                                          timeout=timeout)
            flags = np.zeros(chans, np.uint8)
            stream = self._ai.in_stream
            if "overload" in self._flags_supported and stream.overloaded_chans_exist:
                self._flag(flags, stream.overloaded_chans, FLAG_OVERRANGE)
            if "open" in self._flags_supported and stream.open_chans_exist:
                self._flag(flags, stream.open_chans, FLAG_FAULT)
        except BaseException as exc:
            raise self._input_failure(translate(exc, f"reading {n} samples", self.daqmx)) \
                from None
        data = self._buf * self._scale[:, None]
        over = np.max(np.abs(data), axis=1) >= 0.999 * self._fs
        flags[over] |= FLAG_OVERRANGE
        if self._monitor is not None and self._monitor.lost:
            # the vibrometer says its signal is gone: the simulator's sensor fault
            for i, ch in enumerate(self.request.channels):
                if ch.role in (Role.BEAM_VELOCITY, Role.BEAM_DISPLACEMENT):
                    flags[i] |= FLAG_FAULT
        blk = Block(index=self._read, data=data, flags=flags)
        self._read += n
        return blk

    def _input_failure(self, err: BaseException) -> BaseException:
        """An input error (an overwritten buffer, a FIFO overflow, a timeout) stops the inputs
        only when the output runs on its own clock (start_trigger): the AO task plays on and
        takes the engine's ramp-down through :meth:`play_out`. Anything else: fail safe."""
        if isinstance(err, INPUT_ERRORS) and self.sync == "start_trigger" and self._ao is not None:
            with contextlib.suppress(Exception):
                self._ai.stop()
            self._release(("_ai",))
            err.output_running = True
        else:
            self._fail_safe()
        return err

    def play_out(self, blocks) -> None:
        """After an input error that left the output running: write ``blocks``, return once the
        AO task has generated every sample written; else (a failure, or not within the drive's
        length plus 2 s) 0 V at once and the error raised. The contract's optional part."""
        if self._stopped or self._ao is None:
            raise DeviceError("backend not running")
        for block in blocks:
            self._write_checked(block)
        deadline = time.monotonic() + (self._written - self._read) / self.info.sample_rate_hz + 2
        try:
            while self._ao.out_stream.total_samp_per_chan_generated < self._written:
                if time.monotonic() > deadline:
                    raise DeviceError("the output did not play out the ramp-down in time")
                if self.watchdog is not None:
                    self.watchdog.kick()
                time.sleep(0.005)  # real hardware: the AO task plays at its sample clock
        except BaseException as exc:
            self._fail_safe()
            raise translate(exc, "playing out the ramp-down", self.daqmx) from None

    def attach_monitor(self, monitor) -> None:
        """The vibrometer's signal monitor (the contract's optional part): while its ``lost``
        is true, the beam channels' blocks are flagged as sensor faults."""
        self._monitor = monitor

    @classmethod
    def emergency_zero(cls, spec, request) -> bool:
        """0 V on the request's AO channel from another process (the supervisor, after the
        worker died): the contract's optional part. Never raises."""
        try:
            return zero_output(load_daqmx(), request.ao_physical, request.ao_range_v)
        except Exception:  # noqa: BLE001 - no driver: nothing was ever output
            return False

    def stop(self) -> None:
        """Output to 0 V, tasks stopped and released. Idempotent; never raises for cleanup."""
        if self._stopped:
            return
        self._stopped = True
        self._fail_safe()

    # ---- internals ---------------------------------------------------------------------------

    def _query_flags(self, stream) -> set[str]:
        """Which of the module's overload and open-channel flags can be read: asked once, so
        a module without them does not fail every read; the run is told what it lacks."""
        supported = set()
        for name, prop in (("overload", "overloaded_chans_exist"), ("open", "open_chans_exist")):
            try:
                getattr(stream, prop)
                supported.add(name)
            except Exception:  # noqa: BLE001 - any refusal means: this module has no such flag
                self._warn(f"{self.device}: the input module reports no {name} flags; that "
                           "protection rests on the full-scale check alone")
        return supported

    def _arm_watchdog(self) -> str:
        """Configure the hardware watchdog if asked; what the log says about it."""
        if self._watchdog_s <= 0:
            return "not asked for (rig file: daq.watchdog)"
        try:
            self.watchdog = HardwareWatchdog(self.daqmx, self.device, self.request.ao_physical,
                                             self._watchdog_s)
        except WatchdogUnsupportedError as exc:
            self._warn(f"{self.device}: {exc}; only the software paths set 0 V")
            return str(exc)
        return f"armed: 0 V on {self.request.ao_physical} after {self._watchdog_s:g} s"

    def _write_checked(self, drive: np.ndarray) -> None:
        arr = check_drive(drive, self.request.ao_range_v)
        if self.watchdog is not None and self._started:
            self.watchdog.kick()
        try:
            self._writer.write_many_sample(arr, timeout=10.0)
        except BaseException as exc:
            self._fail_safe()
            raise translate(exc, f"writing {arr.size} drive samples", self.daqmx) from None
        self._written += arr.size

    def _flag(self, flags, names, bit) -> None:
        names = names if isinstance(names, list | tuple) else [names]
        for name in names:
            for i, ch in enumerate(self.request.channels):
                if ch.physical and ch.physical in str(name):
                    flags[i] |= bit

    def _fail_safe(self) -> None:
        """Stop, put 0 V on the output, release: each step tried whatever the others do."""
        # cleanup goes on whatever each step raises
        if self.watchdog is not None:
            self.watchdog.close()
            self.watchdog = None
        for task in (self._ao, self._ai):
            if task is not None:
                with contextlib.suppress(Exception):
                    task.stop()
        if self._ao is not None:
            with contextlib.suppress(Exception):
                self._ao.close()
            self._ao = None
            self._zero_output()
        self._release()

    def _zero_output(self) -> None:
        zero_output(self.daqmx, self.request.ao_physical, self.request.ao_range_v)

    def _release(self, attrs=("_ai", "_ao")) -> None:
        for attr in attrs:
            task = getattr(self, attr)
            if task is not None:
                with contextlib.suppress(Exception):
                    task.close()
                setattr(self, attr, None)


def zero_output(daqmx, ao_physical: str, ao_range_v: float) -> bool:
    """Write 0 V to an AO channel through a fresh on-demand task (a stopped AO channel holds
    its last value). Never raises; returns whether the write went through. Used by every stop
    path and by the supervisor when the worker process died."""
    try:
        task = daqmx.Task()
    except Exception:  # noqa: BLE001 - no driver: nothing was ever output
        return False
    try:
        task.ao_channels.add_ao_voltage_chan(ao_physical, min_val=-ao_range_v,
                                             max_val=ao_range_v)
        task.write(0.0, auto_start=True)
        task.stop()
        return True
    except Exception:  # noqa: BLE001
        return False
    finally:
        with contextlib.suppress(Exception):
            task.close()

