"""A fake of the nidaqmx task layer: records every call, emulates the AO -> AI stream on a
virtual clock (the AI channels read back the drive, as a loopback would), and raises the
library's own exception classes with real DAQmx codes. Constants and errors are nidaqmx's.

Every call is bound against the real package's signature (``inspect.signature(...).bind``)
and every property set must exist on the real class, so a misspelt keyword or property in
the backend fails its tests as it would fail on hardware.
"""

from __future__ import annotations

import inspect
import types

import nidaqmx
import numpy as np
from nidaqmx import constants, errors, stream_readers, stream_writers
from nidaqmx import types as nidaqmx_types
from nidaqmx.system import WatchdogTask
from nidaqmx.task import OutStream, Timing
from nidaqmx.task.channels import AIChannel, AOChannel
from nidaqmx.task.collections import AIChannelCollection, AOChannelCollection
from nidaqmx.task.triggering import StartTrigger


def real(function, *args, **kwargs) -> None:
    """Bind a call against the real nidaqmx method: TypeError for a keyword it does not take."""
    try:
        inspect.signature(function).bind(None, *args, **kwargs)
    except TypeError as exc:
        raise TypeError(f"nidaqmx {function.__qualname__}: {exc}") from None


def bound(function, *args, **kwargs) -> dict:
    """The call's arguments by name, defaults filled in, bound against the real method."""
    real(function, *args, **kwargs)
    b = inspect.signature(function).bind(None, *args, **kwargs)
    b.apply_defaults()
    return b.arguments


def real_property(cls, name: str) -> None:
    """A property set on a fake must exist on the real class."""
    if not isinstance(getattr(cls, name, None), property):
        raise AttributeError(f"nidaqmx {cls.__name__} has no property {name!r}")


class FakeDevice:
    """What the fake tasks share: the stream, the output terminal, the call log, faults."""

    def __init__(self, *, rate_coercion=None, fail=None, driver_present=True,
                 watchdog_supported=True, output_file=None, unsupported_flags=(),
                 ao_rate_coercion=None, hardware=None):
        self.calls: list[tuple] = []
        self.tasks: list[FakeTask] = []
        self.watchdogs: list[FakeWatchdogTask] = []
        self.watchdog_supported = watchdog_supported
        self.unsupported_flags = set(unsupported_flags)  # "overload", "open"
        self.ao_coerce = ao_rate_coercion
        # the AO terminal, shared through a file by processes that drive the same fake device
        self.output_file = output_file
        self.written = 0
        self.read = 0
        self.output_voltage = 0.0
        self.ao_samples: list[np.ndarray] = []
        self.running = False
        self.coerce = rate_coercion or (lambda r: r)
        self.fail = dict(fail or {})  # {"read": (call_number, code), "write": ..., "start": ...}
        self.counts = {"read": 0, "write": 0, "start": 0}
        self.driver_present = driver_present
        self.overloaded: list[str] = []
        self.open: list[str] = []
        # what System.local().devices finds: name -> {property: value} (a chassis lists its
        # modules' names under "chassis_module_devices")
        self.hardware = dict(hardware or {})

    @property
    def output_voltage(self) -> float:
        return self._output

    @output_voltage.setter
    def output_voltage(self, value: float) -> None:
        self._output = value
        if self.output_file is not None:
            with open(self.output_file, "a") as fh:
                fh.write(f"{value!r}\n")

    def log(self, *call):
        self.calls.append(call)

    def maybe_fail(self, what, task):
        self.counts[what] += 1
        spec = self.fail.get(what)
        if spec and self.counts[what] == spec[0]:
            code = spec[1]
            msg = f"Fake DAQmx error {code} on {what}"
            if what == "read":
                raise errors.DaqReadError(msg, code, 0, task.name)
            if what == "write":
                raise errors.DaqWriteError(msg, code, 0, task.name)
            raise errors.DaqError(msg, code, task.name)

    def namespace(self):
        dev = self

        def task_factory(*a, **k):
            if not dev.driver_present:
                raise errors.DaqNotFoundError("Could not find an installation of NI-DAQmx.")
            t = FakeTask(dev, f"task{len(dev.tasks)}")
            dev.tasks.append(t)
            dev.log("Task", t.name)
            return t

        def watchdog_factory(device_name, task_name="", timeout=10):
            if not dev.watchdog_supported:
                raise errors.DaqError("Watchdog timer is not supported by this device", -200452)
            wd = FakeWatchdogTask(dev, device_name, timeout)
            dev.watchdogs.append(wd)
            return wd

        return types.SimpleNamespace(
            Task=task_factory, constants=constants, errors=errors,
            stream_readers=types.SimpleNamespace(AnalogMultiChannelReader=FakeReader),
            stream_writers=types.SimpleNamespace(AnalogSingleChannelWriter=FakeWriter),
            system=types.SimpleNamespace(WatchdogTask=watchdog_factory,
                                         System=FakeSystem.of(dev)),
            types=nidaqmx_types,
        )


class FakeWatchdogTask:
    """A DAQmx watchdog: records its configuration, starts and resets."""

    def __init__(self, dev, device_name, timeout):
        self.dev, self.device_name, self.timeout = dev, device_name, timeout
        self.states = None
        self.resets = 0
        self.started = self.closed = False
        dev.log("WatchdogTask", device_name, timeout)

    def cfg_watchdog_ao_expir_states(self, expiration_states):
        real(WatchdogTask.cfg_watchdog_ao_expir_states, expiration_states)
        self.states = list(expiration_states)
        return self.states

    def start(self):
        self.started = True

    def reset_timer(self):
        self.resets += 1

    def stop(self):
        self.started = False

    def close(self):
        self.closed = True


class FakeChannel:
    def __init__(self, task, kind, physical, params):
        object.__setattr__(self, "_task", task)
        object.__setattr__(self, "kind", kind)
        object.__setattr__(self, "physical", physical)
        object.__setattr__(self, "params", params)
        object.__setattr__(self, "props", {})

    def __setattr__(self, name, value):
        real_property(AOChannel if self.kind == "add_ao_voltage_chan" else AIChannel, name)
        self.props[name] = value
        self._task.dev.log("set", self._task.name, self.physical, name, value)


class FakeChannels:
    def __init__(self, task):
        self.task = task
        self.list: list[FakeChannel] = []

    def _add(self, kind, physical, params):
        ch = FakeChannel(self.task, kind, physical, params)
        self.list.append(ch)
        self.task.dev.log(kind, self.task.name, physical, params)
        return ch

    def add_ai_accel_chan(self, physical_channel, **kw):
        real(AIChannelCollection.add_ai_accel_chan, physical_channel, **kw)
        return self._add("add_ai_accel_chan", physical_channel, kw)

    def add_ai_voltage_chan(self, physical_channel, **kw):
        real(AIChannelCollection.add_ai_voltage_chan, physical_channel, **kw)
        return self._add("add_ai_voltage_chan", physical_channel, kw)

    def add_ao_voltage_chan(self, physical_channel, **kw):
        real(AOChannelCollection.add_ao_voltage_chan, physical_channel, **kw)
        return self._add("add_ao_voltage_chan", physical_channel, kw)


class FakeTiming:
    def __init__(self, task):
        self.task = task
        self._rate = None

    def cfg_samp_clk_timing(self, *args, **kwargs):
        a = bound(Timing.cfg_samp_clk_timing, *args, **kwargs)
        dev = self.task.dev
        is_ao = any(c.kind == "add_ao_voltage_chan" for c in self.task.ao_channels.list)
        self._rate = (dev.ao_coerce or dev.coerce)(a["rate"]) if is_ao else dev.coerce(a["rate"])
        self.task.dev.log("cfg_samp_clk_timing", self.task.name, a["rate"], a["source"],
                          a["sample_mode"], a["samps_per_chan"])

    @property
    def samp_clk_rate(self):
        return self._rate


class FakeStartTrigger:
    def __init__(self, task):
        self.task = task

    def cfg_dig_edge_start_trig(self, *args, **kwargs):
        a = bound(StartTrigger.cfg_dig_edge_start_trig, *args, **kwargs)
        self.task.dev.log("cfg_dig_edge_start_trig", self.task.name, a["trigger_source"])


class FakeOutStream:
    def __init__(self, task):
        object.__setattr__(self, "task", task)

    @property
    def total_samp_per_chan_generated(self):
        real_property(OutStream, "total_samp_per_chan_generated")
        return self.task.dev.written  # the fake's output plays everything at once

    def __setattr__(self, name, value):
        real_property(OutStream, name)
        self.task.dev.log("out_stream", self.task.name, name, value)
        object.__setattr__(self, name, value)


class FakeInStream:
    def __init__(self, task):
        self.task = task

    def _supported(self, name):
        if name in self.task.dev.unsupported_flags:
            raise errors.DaqError("Specified property is not supported by the device or is "
                                  "not applicable to the task.", -200452, self.task.name)

    @property
    def overloaded_chans_exist(self):
        self._supported("overload")
        return bool(self.task.dev.overloaded)

    @property
    def overloaded_chans(self):
        return list(self.task.dev.overloaded)

    @property
    def open_chans_exist(self):
        self._supported("open")
        return bool(self.task.dev.open)

    @property
    def open_chans(self):
        return list(self.task.dev.open)


class FakeTask:
    def __init__(self, dev, name):
        self.dev = dev
        self.name = name
        self.ai_channels = FakeChannels(self)
        self.ao_channels = FakeChannels(self)
        self.timing = FakeTiming(self)
        self.triggers = types.SimpleNamespace(start_trigger=FakeStartTrigger(self))
        self.out_stream = FakeOutStream(self)
        self.in_stream = FakeInStream(self)
        self.started = False
        self.closed = False

    def start(self):
        self.dev.maybe_fail("start", self)
        self.dev.log("start", self.name)
        self.started = True

    def stop(self):
        self.dev.log("stop", self.name)
        self.started = False  # a stopped AO channel keeps its last value

    def close(self):
        self.dev.log("close", self.name)
        self.closed = True

    def write(self, data, auto_start=False, timeout=10.0):
        real(nidaqmx.Task.write, data, auto_start=auto_start, timeout=timeout)
        self.dev.log("write", self.name, data, auto_start)
        self.dev.output_voltage = float(np.atleast_1d(data)[-1])


class FakeWriter:
    def __init__(self, out_stream):
        self.task = out_stream.task

    def write_many_sample(self, data, timeout=10.0):
        real(stream_writers.AnalogSingleChannelWriter.write_many_sample, data, timeout=timeout)
        dev = self.task.dev
        dev.maybe_fail("write", self.task)
        dev.log("write_many_sample", self.task.name, data.size)
        dev.ao_samples.append(np.array(data))
        dev.written += data.size
        dev.output_voltage = float(data[-1])
        return data.size


class FakeReader:
    def __init__(self, in_stream):
        self.task = in_stream.task

    def read_many_sample(self, data, number_of_samples_per_channel=-1, timeout=10.0):
        real(stream_readers.AnalogMultiChannelReader.read_many_sample, data,
             number_of_samples_per_channel=number_of_samples_per_channel, timeout=timeout)
        dev = self.task.dev
        n = number_of_samples_per_channel
        dev.maybe_fail("read", self.task)
        if dev.read + n > dev.written:
            # the output ran dry: DAQmx stops it rather than regenerate old samples
            dev.output_voltage = dev.output_voltage
            raise errors.DaqReadError(
                "Onboard device memory underflow / regeneration not allowed", -200290, 0,
                self.task.name)
        drive = np.concatenate(dev.ao_samples)[dev.read:dev.read + n]
        # loopback, row by channel in the task's order: an accelerometer reads 1 g per volt of
        # drive, the k-th voltage channel reads 0.5**k V per volt
        k = 0
        for row, ch in enumerate(self.task.ai_channels.list):
            if ch.kind == "add_ai_accel_chan":
                data[row, :] = 9.80665 * drive
            else:
                data[row, :] = 0.5**k * drive
                k += 1
        dev.read += n
        dev.log("read_many_sample", self.task.name, n, timeout)
        return n


class FakeDaqDevice:
    """A ``nidaqmx.system.Device``: only the real class's properties can be read (any other
    name is an AttributeError, as a misspelt property would be on hardware); a property the
    fake's hardware does not list raises the driver's own error (a module without it)."""

    def __init__(self, dev, name, props):
        object.__setattr__(self, "_dev", dev)
        object.__setattr__(self, "name", name)
        object.__setattr__(self, "_props", props)

    def __getattr__(self, item):
        from nidaqmx.system import Device

        real_property(Device, item)
        if item not in self._props:
            raise errors.DaqError(f"Specified property is not supported by the device: {item}",
                                  -200197)
        value = self._props[item]
        if item == "chassis_module_devices":
            return [FakeDaqDevice(self._dev, n, self._dev.hardware[n]) for n in value]
        if item in ("ai_physical_chans", "ao_physical_chans"):
            return [types.SimpleNamespace(name=n) for n in value]
        return value

    def __setattr__(self, name, value):
        raise AttributeError("device properties are read-only here")


class FakeSystem:
    """``nidaqmx.system.System``: ``local().devices`` lists the fake's hardware."""

    def __init__(self, dev):
        self._dev = dev

    @classmethod
    def of(cls, dev):
        return types.SimpleNamespace(local=lambda: cls(dev))

    @property
    def devices(self):
        real_property(nidaqmx.system.System, "devices")
        if not self._dev.driver_present:
            raise errors.DaqNotFoundError("Could not find an installation of NI-DAQmx.")
        inside = {m for p in self._dev.hardware.values()
                  for m in p.get("chassis_module_devices", ())}
        return [FakeDaqDevice(self._dev, n, p) for n, p in self._dev.hardware.items()
                if n not in inside]
