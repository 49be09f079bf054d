"""The simulated rig as a :class:`drivers.base.Backend`, registered as ``sim``.

A virtual clock advanced by :meth:`SimBackend.read`: each read consumes as many queued drive
samples as it returns input samples, pushes them through amplifier, shaker, specimen, sensors
and ADC, and delivers the readings ``latency`` samples later, as a delta-sigma DAQ does. It
raises the project's exceptions where hardware would raise its own: drive underflow when the
queue runs dry, input overflow when a paced run falls behind, device errors on request.

It delivers the channels the request names, in the request's order, by role (base
acceleration, beam velocity, beam displacement, and those it computes from its model:
:mod:`sim.model_channels`); with no channels requested it delivers the first three. Spec
options: see :mod:`sim.spec`.
"""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from drivers.base import (
    BackendError,
    BackendInfo,
    BackendRequest,
    BackendSpec,
    BackendSpecError,
    Block,
    ChannelInfo,
    DeviceError,
    DriveUnderflowError,
)
from drivers.daq_errors import ERROR_CLASSES, INPUT_ERRORS
from drivers.drive_check import check_drive
from sim.acquisition import acquire
from sim.config import SimConfig
from sim.drive_queue import DriveQueue
from sim.faults import ONCE, amplifier_limit, sensor_fault_mask, stiffness_factor
from sim.model_channels import MODEL_ROLES, ModelChannels
from sim.noise import ChunkedNormals
from sim.pacing import CODE_DRIVE_UNDERFLOW, PacedClock
from sim.plant import (
    OUT_BEAM_V,
    OUT_BEAM_X,
    OUT_ROWS,
    P_K1,
    P_YLIM,
    STATE_SIZE,
    X_BEAM,
    XD_BEAM,
    plant_vector,
)
from sim.sensors import (
    SENSOR_ROLES,
    SENSOR_STATE,
    SS_DISPLACEMENT_ZERO,
    UNITS,
    full_scales,
    sense,
    sensor_vector,
)
from sim.spec import config_from_spec


class SimBackend:
    """Simulated rig. See the module docstring.

    Parameters
    ----------
    config : SimConfig
        The rig's physics and sensors.
    request : BackendRequest
        Sample rate and block size asked for by the run (the rate is coerced by the ADC model).
    clock, sleep : callables
        Wall-clock source and sleep for paced runs; injectable so tests never wait.
    """

    def __init__(
        self,
        config: SimConfig | None = None,
        request: BackendRequest | None = None,
        *,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        self.config = config or SimConfig()
        self.request = request or BackendRequest()
        cfg = self.config
        rate = cfg.adc.coerce_rate(self.request.sample_rate_hz)
        self._rate = rate
        self._plant = plant_vector(cfg.motor, cfg.shaker, rate, cfg.substeps)
        self._k1 = float(self._plant[P_K1])
        self._sensors = sensor_vector(cfg.accelerometer, cfg.vibrometer, cfg.adc, rate)
        scales = full_scales(cfg.accelerometer, cfg.vibrometer, cfg.adc)
        lsb = cfg.adc.lsb_v
        resolutions = (lsb / cfg.accelerometer.volts_per_si, lsb * cfg.vibrometer.velocity_scale,
                       lsb * cfg.vibrometer.displacement_scale)
        coupling = (cfg.accelerometer.ac_coupling_hz, 0.0, 0.0)
        # the simulated sensors, one per role, in the kernel's row order
        own = {role: ChannelInfo(role.name.lower().split("_", 1)[1], u, fs, r, role, hp)
               for role, u, fs, r, hp in zip(SENSOR_ROLES, UNITS, scales, resolutions, coupling,
                                             strict=True)}
        wanted = [(c.role, c.name) for c in self.request.channels] or [
            (r, own[r].name) for r in SENSOR_ROLES]
        self._model = ModelChannels.of(self.request.channels, cfg.channel_noise, cfg.adc,
                                       cfg.adc.latency_samples, cfg.seed, cfg.channel_gain)
        model = self._model.info() if self._model is not None else {}
        for role, name in wanted:
            if role not in own and name not in model:
                raise BackendSpecError(
                    f"the simulated rig cannot simulate channel {name!r} ({role}); it has: "
                    f"{', '.join([*(r.value for r in SENSOR_ROLES), *MODEL_ROLES])}")
        channels = tuple(replace(own[role], name=name) if role in own else model[name]
                         for role, name in wanted)
        extra = list(model)
        order = [SENSOR_ROLES.index(role) if role in own else len(SENSOR_ROLES) +
                 extra.index(name) for role, name in wanted]
        # rows of the kernel's output in the request's order (None: already in that order)
        self._rows = None if order == list(range(len(order))) else np.array(order)
        self.info = BackendInfo(
            sample_rate_hz=rate,
            requested_rate_hz=self.request.sample_rate_hz,
            channels=channels,
            ao_range_v=self.request.ao_range_v,
            ai_latency_samples=cfg.adc.latency_samples if cfg.reported_latency_samples is None
            else cfg.reported_latency_samples,
            description=f"simulated rig ({cfg.adc.module} ADC, {cfg.vibrometer.frame} frame)",
            simulated=True,
            virtual_clock=cfg.pace == 0,
            vibrometer_frame=cfg.vibrometer.frame,
            rest_displacement_m=cfg.rest_displacement,
            settings={
                "velocity_scale_m_s_per_v": cfg.vibrometer.velocity_scale,
                "displacement_scale_m_per_v": cfg.vibrometer.displacement_scale,
                "accelerometer_sensitivity_v_per_g": cfg.accelerometer.sensitivity_v_per_g,
            },
        )
        self._noise = ChunkedNormals(np.random.default_rng(cfg.seed), 2)
        self._state = np.zeros(STATE_SIZE)
        self._state[X_BEAM] = cfg.rest_displacement
        self._state[XD_BEAM] = cfg.initial_velocity
        self._sstate = np.zeros(SENSOR_STATE)
        self._sstate[SS_DISPLACEMENT_ZERO] = cfg.rest_displacement  # decoder reset at rest
        self._queue = DriveQueue()
        self._plant_index = 0  # samples of drive consumed by the plant
        self._delivered = 0  # AI samples delivered so far
        self._lost = 0  # AI samples lost by an injected fault (the index jumps over them)
        lat = cfg.adc.latency_samples
        self._ring = np.zeros((3, lat))  # AI latency line
        self._ring_flags = np.zeros((3, lat), dtype=np.uint8)
        self._ring_pos = np.zeros(1, dtype=np.int64)
        self._phys = np.empty((OUT_ROWS, max(self.request.block_size, 1)))
        self._flags = np.empty((3, max(self.request.block_size, 1)), dtype=np.uint8)
        self._started = False
        self._stopped = False
        self._failed: Exception | None = None
        self._inputs_failed: BackendError | None = None  # an input error: the output runs on
        self._paced = PacedClock(rate, cfg.pace, cfg.buffer_seconds, clock, sleep)
        self._last_drive_v = 0.0
        self._drive_before = 0.0  # the last drive sample, for the fractional latency
        self._faults = cfg.faults
        self._fired: set[int] = set()

    # ---- construction from a spec string --------------------------------------------------

    @classmethod
    def from_spec(cls, spec: BackendSpec, request: BackendRequest) -> SimBackend:
        """``sim:key=value,...`` on the rig file's simulator configuration (``request.extras``)."""
        base = request.extras.get("sim")
        cfg = config_from_spec(spec, base if isinstance(base, SimConfig) else SimConfig())
        return cls(cfg, request)

    # ---- the contract ---------------------------------------------------------------------

    @property
    def drive_queued(self) -> int:
        return self._queue.size

    @property
    def output_voltage(self) -> float:
        """The voltage at the AO terminal now (0 after stop)."""
        return 0.0 if self._stopped else self._last_drive_v

    @property
    def samples_read(self) -> int:
        return self._delivered

    def start(self, first_block: np.ndarray) -> None:
        if self._started:
            raise DeviceError("backend already started")
        if self._stopped:
            raise DeviceError("backend was stopped; open a new one")
        self._enqueue(first_block)
        self._started = True
        # the latency line holds what the inputs read at rest before the start
        lat = self._ring.shape[1]
        if lat:
            rest = self._rest_phys(lat)
            # given as acquire gives it (a slice of a wider array): sense compiles once for
            # both calls, not once more for a contiguous one (0.7 s of a fresh clone's run)
            sliced = np.empty((rest.shape[0], lat + 1))[:, :lat]
            sliced[:] = rest
            flags = np.zeros((3, lat), dtype=np.uint8)
            sense(sliced, self._noise.next(lat), self._sensors, self._sstate, 0, self._ring,
                  flags)
            self._ring_flags[:] = flags
        if self.config.pace > 0:
            self._warm_up()  # a paced rig's clock starts now: no compilation after this
        self._paced.start()

    def _warm_up(self) -> None:
        """Run the compiled kernel once on copies of the state (loads it from numba's cache)."""
        n = 1
        acquire(self._state.copy(), np.zeros(n), self._plant, self.config.substeps,
                np.empty((OUT_ROWS, n)), self._sensors, self._sstate.copy(), np.zeros((2, n)),
                0, self._ring.copy(), self._ring_flags.copy(), self._ring_pos.copy(),
                np.empty((3, n)), np.empty((3, n), dtype=np.uint8), np.zeros(3, np.uint8))

    def write(self, drive: np.ndarray) -> None:
        self._check_running()
        self._enqueue(drive)

    def read(self, n: int, timeout: float = 10.0) -> Block:
        self._check_running()
        if self._inputs_failed is not None:
            raise self._inputs_failed
        if n < 1:
            raise ValueError(f"read needs n >= 1, got {n}")
        start = self._delivered
        if self.config.pace > 0:
            self._pace(start + n, timeout)
        if self._faults:
            self._fire_faults((start + n) / self._rate)
        if self._queue.size < n:
            self._fail(DriveUnderflowError(
                f"drive underflow at sample {self._plant_index}: {self._queue.size} samples "
                f"queued, {n} needed (regeneration is not allowed)",
                code=CODE_DRIVE_UNDERFLOW, sample_index=self._plant_index,
            ))
        drive = self._queue.take(n)
        data, block_flags = self._acquire(drive)
        self._last_drive_v = float(drive[-1])
        self._delivered = start + n
        if self._rows is not None:
            data, block_flags = data[self._rows], block_flags[self._rows]
        return Block(index=start + self._lost, data=data, flags=block_flags)

    def _fire_faults(self, t_end: float) -> None:
        """The one-time faults due before ``t_end`` (s): kill, device error, underflow, loss."""
        for i, f in enumerate(self._faults):
            if i in self._fired or f.kind not in ONCE:
                continue
            if f.at_s < t_end:
                self._fired.add(i)
                if f.kind == "process_kill":  # what no handler can catch: the supervisor's case
                    os.kill(os.getpid(), getattr(signal, "SIGKILL", signal.SIGTERM))
                if f.kind == "device_error":
                    self._device_error(int(f.effective_value))
                if f.kind == "drive_underflow":
                    self._fail(DriveUnderflowError(
                        "output stopped: the host did not write drive data in time",
                        code=CODE_DRIVE_UNDERFLOW, sample_index=self._plant_index,
                    ))
                self._skip(int(f.effective_value))

    def _device_error(self, code: int) -> None:
        cls = ERROR_CLASSES.get(code, DeviceError)
        if not issubclass(cls, INPUT_ERRORS):
            self._fail(cls("simulated device error", code=code, sample_index=self._plant_index))
        if self._inputs_failed is None:  # the inputs stop; the output plays on
            self._inputs_failed = cls("simulated device error: the inputs stopped", code=code,
                                      sample_index=self._plant_index, output_running=True)
            raise self._inputs_failed

    def play_out(self, blocks) -> None:
        """After an input error: output ``blocks`` after the drive queued, reading nothing;
        returns once all of it has been output (the contract's optional part)."""
        self._check_running()
        for block in blocks:
            self._enqueue(block)
        step = max(self.request.block_size, 1)
        while self._queue.size:
            n = min(step, self._queue.size)
            if self.config.pace > 0:
                self._pace(self._delivered + n, 10.0)
            if self._faults:
                self._fire_faults((self._delivered + n) / self._rate)
            drive = self._queue.take(n)
            self._acquire(drive)
            self._last_drive_v = float(drive[-1])
            self._delivered += n

    def stop(self) -> None:
        """Output to 0 V and stop. Idempotent; the simulated rig cannot fail to stop."""
        self._stopped = True
        self._queue.clear()
        self._last_drive_v = 0.0

    # ---- internals ------------------------------------------------------------------------

    def _check_running(self) -> None:
        if self._failed is not None:
            raise self._failed
        if self._stopped:
            raise DeviceError("backend is stopped")
        if not self._started:
            raise DeviceError("backend not started: call start(first_block) first")

    def _fail(self, exc: Exception):
        """Hardware stops on an error: output to 0 V, every later call re-raises."""
        self._failed = exc
        self._queue.clear()
        self._last_drive_v = 0.0
        raise exc

    def _enqueue(self, drive: np.ndarray) -> None:
        arr = check_drive(drive, self.info.ao_range_v)
        self._queue.append(arr)

    def _skip(self, n_lost: int) -> None:
        """Lose ``n_lost`` input samples: the plant runs on, nothing is delivered for them."""
        if n_lost <= 0:
            return
        if self._queue.size < n_lost:
            self._fail(DriveUnderflowError(
                "drive underflow while samples were lost", code=CODE_DRIVE_UNDERFLOW,
                sample_index=self._plant_index,
            ))
        self._acquire(self._queue.take(n_lost))
        self._lost += n_lost

    def _acquire(self, drive: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Run plant, sensors and latency line over ``drive``; return readings and flags."""
        n = drive.size
        mu = self.config.adc.latency_fraction
        if mu > 0 and n:  # a fraction of a sample more skew: interpolate the drive
            before, self._drive_before = self._drive_before, float(drive[-1])
            drive = (1.0 - mu) * drive + mu * np.concatenate(([before], drive[:-1]))
        if self._phys.shape[1] < n:
            self._phys = np.empty((OUT_ROWS, n))
        if self._faults:
            t0, t1 = self._plant_index / self._rate, (self._plant_index + n) / self._rate
            self._plant[P_YLIM] = amplifier_limit(self._faults, t0,
                                                  self.config.shaker.input_limit_v)
            self._plant[P_K1] = self._k1 * stiffness_factor(self._faults, t0)
            mask = sensor_fault_mask(self._faults, t0, t1)
        else:
            mask = 0
        out = np.empty((3, n))
        if self._flags.shape[1] != n:
            self._flags = np.empty((3, n), dtype=np.uint8)
        flags = self._flags
        block_flags = np.zeros(3, dtype=np.uint8)
        acquire(
            self._state, drive, self._plant, self.config.substeps, self._phys, self._sensors,
            self._sstate, self._noise.next(n), mask, self._ring, self._ring_flags,
            self._ring_pos, out, flags, block_flags,
        )
        self._plant_index += n
        if self._model is not None:  # the channels computed from the model, after the sensors
            values, model_flags = self._model.read(self._phys, n)
            out, block_flags = np.vstack([out, values]), np.concatenate([block_flags,
                                                                         model_flags])
        stroke = self.config.shaker.stroke_limit
        if abs(self._state[0]) > stroke:
            self._fail(DeviceError(
                f"shaker over-travel: the armature passed +-{stroke * 1e3:.0f} mm and the "
                "amplifier's interlock tripped", sample_index=self._plant_index,
            ))
        return out, block_flags

    def _rest_phys(self, n: int) -> np.ndarray:
        phys = np.zeros((OUT_ROWS, n))
        phys[OUT_BEAM_X, :] = self._state[X_BEAM]
        phys[OUT_BEAM_V, :] = self._state[XD_BEAM]
        return phys

    def _pace(self, upto_index: int, timeout: float) -> None:
        """Hold the virtual clock to ``pace`` times wall-clock time (:mod:`sim.pacing`)."""
        error = self._paced.check(upto_index, self._plant_index, self._queue.size, self._delivered,
                                  timeout)
        if error is not None:
            self._fail(error)

    @property
    def clock_slip_s(self) -> float:
        """Paced runs: wall-clock time the simulated clock stood still for host stalls."""
        return self._paced.slip_s
