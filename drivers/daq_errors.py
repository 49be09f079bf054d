"""NI-DAQmx errors as the project's exceptions: the codes the rig meets, each with the
exception it becomes and a hint for a person; every other nidaqmx exception type becomes a
:class:`~drivers.base.DeviceError`, so no library traceback reaches the operator."""

from __future__ import annotations

from drivers.base import (
    BackendError,
    DeviceError,
    DeviceNotFoundError,
    DriveUnderflowError,
    InputOverflowError,
    ReadTimeoutError,
)

#: DAQmx error codes and the project exception each becomes.
ERROR_CLASSES: dict[int, type[BackendError]] = {
    -200279: InputOverflowError,  # input buffer overwritten: reading too slowly
    -200010: InputOverflowError,  # input FIFO overflow
    -200361: InputOverflowError,  # onboard input FIFO overflow
    -200714: InputOverflowError,  # the driver cannot keep up
    -200284: ReadTimeoutError,  # samples not available in time
    -200290: DriveUnderflowError,  # output stopped to prevent regeneration
    -200016: DriveUnderflowError,  # output FIFO underflow
    -200621: DriveUnderflowError,  # onboard output FIFO underflow
    -200018: DriveUnderflowError,  # DAC conversion attempted before data were available
    -200022: DeviceError,  # resource reserved (another task or program owns the device)
    -200324: DeviceNotFoundError,  # device absent
}
#: The errors that stop an acquisition's inputs only: an output task on its own clock plays on.
INPUT_ERRORS = (InputOverflowError, ReadTimeoutError)
HINTS = {
    -200022: "the device is in use by another task or program",
    -200324: "the device is not connected or its name is wrong (see `rig devices`)",
    -200279: "the program read too slowly",
    -200290: "the program did not write drive data in time",
}


def translate(exc: Exception, what: str, daqmx) -> Exception:
    """A DAQmx error as the project's exception (its code kept); others unchanged."""
    errors = daqmx.errors
    if isinstance(exc, errors.DaqNotFoundError):
        return DeviceNotFoundError(
            "NI-DAQmx driver not found: install NI-DAQmx on this machine to use nidaq: "
            "backends (the simulated rig needs nothing: --backend sim)")
    if isinstance(exc, errors.DaqError):
        code = int(exc.error_code)
        cls = ERROR_CLASSES.get(code, DeviceError)
        hint = HINTS.get(code)
        return cls(f"{what}: {_first_line(exc)}" + (f" ({hint})" if hint else ""), code=code)
    unsupported = tuple(getattr(errors, n) for n in (
        "DaqFunctionNotSupportedError", "DaqNotSupportedError", "FeatureNotSupportedError")
        if hasattr(errors, n))
    if unsupported and isinstance(exc, unsupported):
        return DeviceError(f"{what}: not supported by this NI-DAQmx or device: "
                           f"{_first_line(exc)}")
    rpc = getattr(errors, "RpcError", None)
    if rpc is not None and isinstance(exc, rpc):
        code = getattr(exc, "rpc_code", None)
        return DeviceError(f"{what}: the link to the remote NI-DAQmx failed: {_first_line(exc)}",
                           code=int(code) if isinstance(code, int) else None)
    base = getattr(errors, "Error", None)
    if base is not None and isinstance(exc, base):
        return DeviceError(f"{what}: {type(exc).__name__}: {_first_line(exc)}")
    return exc


def _first_line(exc: Exception) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__
