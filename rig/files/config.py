"""Rig configuration files (``protocols/rigs/*.yaml``): hardware, calibrations, specimen beam,
hard limits and the simulator's parameters, each with its unit.

The file is validated as a whole before anything touches hardware; every error names the file,
the line and the key. :class:`RigConfig` then builds the objects the rest of the product uses:
the :class:`~drivers.base.BackendRequest`, the simulator's :class:`~sim.config.SimConfig`, the
:class:`~sim.motor.MotorParams` of the beam with a given spring and compression.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Literal

from pydantic import Field, Strict, field_validator, model_validator

from drivers.base import STANDARD_GRAVITY, BackendRequest, ChannelRequest, Role
from drivers.polytec import DISPLACEMENT_RANGES, VELOCITY_RANGES
from rig.control.shaker_model import ShakerModel
from rig.files.channels import (
    DEFAULT_CHANNELS,
    ROLE_UNITS,
    ChannelSpec,
    from_legacy,
    validate_list,
)
from rig.files.lab import Lab
from rig.files.mode import Mode
from rig.files.schema import Count, Flag, Model, Name, Q, validate
from rig.files.yamlfile import Document, FileError, load
from sim.motor import MotorParams, specimen_motor

if TYPE_CHECKING:  # the simulator is imported only when a simulated rig is built
    from sim.adc import AdcParams
    from sim.config import SimConfig
    from sim.shaker import ShakerParams

SPEC_VERSION = 1
BUILTIN_RIG = "harne-wang-2015.yaml"
#: Output swings of the OFV-3001 S decoders, V: the velocity output clips at +-10 V, the
#: displacement (fringe counter) output at +-8 V.
VELOCITY_OUTPUT_V = 10.0
DISPLACEMENT_OUTPUT_V = 8.0

#: The longest time from an abort decision to the start of the ramp at the output, s: the
#: drive already queued (queue_blocks x block_size samples) plays out first.
MAX_ABORT_LATENCY_S = 0.5


class Daq(Model):
    """The DAQ. ``queue_blocks`` blocks of ``block_size`` samples of drive are kept queued
    ahead of the output: what the host may lag behind, and what plays out after an abort is
    decided (at most :data:`MAX_ABORT_LATENCY_S`). ``buffer`` is the input buffer: how far the
    host may fall behind in reading before the acquisition overflows."""

    device: str = "cDAQ1"
    sample_rate: Q("frequency", unit="Hz", ge=1000, le=51200) = "4096 Hz"
    block_size: Count = Field(256, ge=32, le=8192)
    module: Literal["ni9234", "x_series"] = "ni9234"
    ai_latency: Count = Field(40, ge=0, le=1000, description="AO-to-AI delay, samples")
    ai_latency_fraction: Q("dimensionless", ge=0, lt=1) = 0.0  # its fractional part
    ai_range: Q("voltage", unit="V", gt=0, le=60) = "5 V"
    ai_bits: Count = Field(24, ge=8, le=32)
    ao_channel: str = "cDAQ1Mod2/ao0"
    ao_range: Q("voltage", unit="V", gt=0, le=10) = "10 V"
    sync: Literal["start_trigger", "shared_clock"] = "start_trigger"
    buffer: Q("time", unit="s", ge=0.5, le=600) = "10 s"
    queue_blocks: Count = Field(4, ge=2, le=64, description="drive blocks kept ahead")
    watchdog: Q("time", unit="s", ge=0, le=10) = "1 s"  # hardware watchdog; 0 s: none

    @model_validator(mode="after")
    def _abort_latency(self):
        latency = self.queue_blocks * self.block_size / self.sample_rate
        if latency > MAX_ABORT_LATENCY_S:
            raise ValueError(
                f"queue_blocks x block_size = {self.queue_blocks * self.block_size} samples = "
                f"{latency:.2f} s of drive queued: an abort would reach the output only after "
                f"that; at most {MAX_ABORT_LATENCY_S:g} s (lower queue_blocks or block_size)")
        return self


class Vibrometer(Model):
    resource: str = "ASRL/dev/ttyS0::INSTR"
    # the VISA implementation: "@py" (pyvisa-py with pyserial: `pip install shaker-rig[hardware]`)
    # or "" (NI-VISA, installed with NI's drivers)
    visa_backend: Literal["", "@py", "@ivi"] = "@py"
    velocity_decoder: Literal["OVD-01", "OVD-02"] = "OVD-01"
    velocity_range: Q("velocity_per_voltage", unit="mm/s/V", gt=0) = "1000 mm/s/V"
    displacement_range: Q("length_per_voltage", unit="um/V", gt=0) = "5120 um/V"
    frame: Literal["lab", "table"] = "lab"
    velocity_noise: Q("velocity", unit="mm/s", ge=0) = "0.2 mm/s"
    # hardware runs poll the controller's signal level (LEV): below this for two polls in a
    # row, the signal is lost (a sensor fault, as the simulator's)
    min_signal_level: Count = Field(1, ge=0, le=1000)
    signal_poll: Q("time", unit="s", ge=0.05, le=10) = "0.5 s"

    @model_validator(mode="after")
    def _ranges_exist(self):
        v = round(self.velocity_range * 1e3, 6)
        table = VELOCITY_RANGES[self.velocity_decoder]
        if v not in table:
            raise ValueError(
                f"velocity_range {v:g} mm/s/V is not a range of the {self.velocity_decoder}; "
                f"allowed: {', '.join(f'{k:g}' for k in sorted(table))} mm/s/V"
            )
        d = round(self.displacement_range * 1e6, 6)
        if d not in DISPLACEMENT_RANGES:
            raise ValueError(
                f"displacement_range {d:g} um/V is not a range of the OVD-10; allowed: "
                f"{', '.join(str(k) for k in DISPLACEMENT_RANGES)} um/V"
            )
        return self

    @property
    def velocity_range_number(self) -> int:
        return VELOCITY_RANGES[self.velocity_decoder][round(self.velocity_range * 1e3, 6)]

    @property
    def displacement_range_number(self) -> int:
        return DISPLACEMENT_RANGES[round(self.displacement_range * 1e6, 6)]


class ShakerResponse(Model):
    """The drive-to-acceleration transfer function measured by ``rig calibrate shaker`` with
    a specimen mounted: the controller's prior gain at every frequency (see
    :mod:`rig.control.shaker_model`). Units are in the keys' names."""

    specimen: str = ""
    frequency_hz: list[Q("dimensionless", gt=0, le=1000)] = Field(min_length=4)
    gain_g_per_v: list[Q("dimensionless", gt=0)]
    phase_deg: list[Q("dimensionless", ge=-360, le=360)]

    @model_validator(mode="after")
    def _table(self):
        n = len(self.frequency_hz)
        if len(self.gain_g_per_v) != n or len(self.phase_deg) != n:
            raise ValueError("frequency_hz, gain_g_per_v and phase_deg must be as long")
        if any(b <= a for a, b in zip(self.frequency_hz, self.frequency_hz[1:], strict=False)):
            raise ValueError("frequency_hz must rise")
        return self


class Shaker(Model):
    model: str = "APS 400 ELECTRO-SEIS"
    armature_mass: Q("mass", unit="kg", gt=0) = "0.9 kg"
    fixture_mass: Q("mass", unit="kg", ge=0) = "1.5 kg"
    suspension_frequency: Q("frequency", unit="Hz", gt=0, le=50) = "2 Hz"
    suspension_damping: Q("dimensionless", ge=0, le=2) = 0.3
    force_per_volt: Q("force_per_voltage", unit="N/V", gt=0) = "50 N/V"
    amplifier_bandwidth: Q("frequency", unit="Hz", gt=10) = "1000 Hz"
    amplifier_input_limit: Q("voltage", unit="V", gt=0, le=10) = "3 V"
    stroke: Q("length", unit="mm", gt=0) = "75 mm"
    response: ShakerResponse | None = None


class Beam(Model):
    youngs_modulus: Q("pressure", unit="GPa", gt=0) = "180 GPa"
    density: Q("density", unit="kg/m^3", gt=0) = "8000 kg/m^3"
    length: Q("length", unit="mm", gt=0) = "147 mm"
    width: Q("length", unit="mm", gt=0) = "12.7 mm"
    thickness: Q("length", unit="mm", gt=0) = "0.508 mm"
    support_mass: Q("mass", unit="g", ge=0) = "32.5 g"
    support_radius: Q("length", unit="mm", ge=0) = "5 mm"
    eta: Q("dimensionless", ge=0, le=2) = 0.04
    eta_a: Q("dimensionless", ge=0, le=100) = 1.0


class Limits(Model):
    """Hard limits of the rig: no protocol may exceed them."""

    base_acceleration: Q("acceleration", unit="g", gt=0, le=50 * STANDARD_GRAVITY) = "4 g"
    drive: Q("voltage", unit="V", gt=0, le=10) = "2.5 V"
    response_velocity: Q("velocity", unit="mm/s", gt=0) = "3000 mm/s"
    ramp_down: Q("time", unit="s", ge=0.1, le=10) = "1 s"
    #: the drive at its limit this long aborts the run ("drive limit reached")
    drive_hold: Q("time", unit="s", ge=0.05, le=60) = "1 s"
    #: the control signal's harmonics and noise over its fundamental (rms ratio) beyond this
    #: is an alarm, and held for the protocol's hold time an abort
    distortion: Q("dimensionless", gt=0, le=10) = 0.2


class Actual(Model):
    """What the simulated rig really is where it differs from the rest of the file (a rig not
    yet calibrated): calibration must find these, the controller never reads them."""

    ai_latency: Q("dimensionless", ge=0, le=1000) | None = None  # samples, fraction allowed
    sensitivity: Q("sensitivity_accel", unit="", gt=0) | None = None
    force_per_volt: Q("force_per_voltage", unit="N/V", gt=0) | None = None
    suspension_frequency: Q("frequency", unit="Hz", gt=0, le=50) | None = None
    suspension_damping: Q("dimensionless", ge=0, le=2) | None = None
    amplifier_bandwidth: Q("frequency", unit="Hz", gt=10) | None = None
    velocity_scale_ratio: Q("dimensionless", gt=0.5, lt=2) | None = None  # true / file


class HistoryEntry(Model):
    """One calibration that made this revision of the file: what changed, from what."""

    date: str
    workflow: str
    revision: Count
    changed: dict[str, str] = Field(default_factory=dict)  # key -> "old -> new"
    result: str = ""
    log: str = ""


class Simulator(Model):
    actual: Actual = Actual()
    seed: Count = Field(0, ge=0, le=2**32 - 1)
    substeps: Count = Field(1, ge=1, le=64)
    ideal_shaker: Flag = False
    initial_well: Literal[1, -1] = 1
    pace: Annotated[float, Strict()] = Field(0.0, ge=0, le=100)


class RigConfig(Model):
    spec: Literal[1]
    name: Name
    description: str = ""
    revision: Count = Field(1, ge=1)
    history: list[HistoryEntry] = Field(default_factory=list)
    daq: Daq = Daq()
    channels: list[ChannelSpec] = Field(default_factory=lambda: [
        ChannelSpec.model_validate(c) for c in DEFAULT_CHANNELS], min_length=3, max_length=32)
    vibrometer: Vibrometer = Vibrometer()
    shaker: Shaker = Shaker()
    beam: Beam = Beam()
    springs: list[Q("stiffness", unit="kN/m", gt=0)] = Field(default_factory=list)
    limits: Limits = Limits()
    lab: Lab = Lab()
    simulator: Simulator = Simulator()
    modes: list[Mode] = Field(default_factory=list, max_length=256)  # rig calibrate mode

    @field_validator("channels", mode="before")
    @classmethod
    def _legacy_channels(cls, value):
        return from_legacy(value)

    @field_validator("channels")
    @classmethod
    def _channel_list(cls, value):
        return validate_list(value)

    def channel(self, role: str) -> ChannelSpec:
        """The channel of ``role`` (a known role, or a new role's name)."""
        for c in self.channels:
            if c.role == role:
                return c
        raise KeyError(f"the rig file has no channel of role {role!r}")

    # ---- what the rest of the product needs ------------------------------------------------

    def motor(self, *, spring_stiffness: float | None = None, kappa: float | None = None,
              preload_ratio: float | None = None, compression: float | None = None) -> MotorParams:
        """This rig's beam with the given specimen setting (see ``sim.motor.specimen_motor``)."""
        b = self.beam
        beam = MotorParams(
            youngs_modulus=b.youngs_modulus, density=b.density, length=b.length, width=b.width,
            thickness=b.thickness, support_mass=b.support_mass, support_radius=b.support_radius,
            eta=b.eta, eta_a=b.eta_a,
        )
        return specimen_motor(beam, spring_stiffness=spring_stiffness, kappa=kappa,
                              preload_ratio=preload_ratio, compression=compression)

    def shaker_model(self, motor: MotorParams) -> ShakerModel:
        """The controller's prior: this rig's shaker carrying ``motor``'s rigid mass."""
        s = self.shaker
        r = s.response
        return ShakerModel(
            moving_mass=s.armature_mass + s.fixture_mass + motor.rigid_mass,
            suspension_frequency_hz=s.suspension_frequency,
            suspension_damping_ratio=s.suspension_damping, force_per_volt=s.force_per_volt,
            amplifier_bandwidth_hz=s.amplifier_bandwidth,
            measured=None if r is None else (tuple(r.frequency_hz), tuple(
                g * STANDARD_GRAVITY for g in r.gain_g_per_v), tuple(r.phase_deg)),
        )

    def shaker_params(self) -> ShakerParams:
        from sim.shaker import ShakerParams

        s, t = self.shaker, self.simulator.actual

        def true(name, file_value):
            v = getattr(t, name)
            return file_value if v is None else v

        return ShakerParams(
            armature_mass=s.armature_mass, fixture_mass=s.fixture_mass,
            suspension_frequency_hz=true("suspension_frequency", s.suspension_frequency),
            suspension_damping_ratio=true("suspension_damping", s.suspension_damping),
            force_per_volt=true("force_per_volt", s.force_per_volt),
            amplifier_bandwidth_hz=true("amplifier_bandwidth", s.amplifier_bandwidth),
            input_limit_v=s.amplifier_input_limit, stroke_limit=s.stroke,
            ideal=self.simulator.ideal_shaker,
        )

    def adc_params(self) -> AdcParams:
        from sim.adc import AdcParams

        d = self.daq
        base = AdcParams.ni9234() if d.module == "ni9234" else AdcParams.x_series()
        true = self.simulator.actual.ai_latency
        whole, frac = (d.ai_latency, d.ai_latency_fraction) if true is None else \
            (int(true), true - int(true))
        return AdcParams(
            module=base.module, input_range_v=d.ai_range, bits=d.ai_bits,
            master_clock_hz=base.master_clock_hz, max_divisor=base.max_divisor,
            max_rate_hz=base.max_rate_hz, latency_samples=whole, latency_fraction=frac,
        )

    def sim_config(self, motor: MotorParams) -> SimConfig:
        from sim.config import SimConfig
        from sim.sensors import AccelerometerParams, VibrometerParams

        acc = self.channel(Role.BASE_ACCELERATION)
        vib = self.vibrometer
        t = self.simulator.actual
        ratio = t.velocity_scale_ratio or 1.0
        return SimConfig(
            motor=motor,
            shaker=self.shaker_params(),
            accelerometer=AccelerometerParams(
                sensitivity_v_per_g=(t.sensitivity or acc.sensitivity) * STANDARD_GRAVITY,
                noise_rms_g=acc.noise / STANDARD_GRAVITY,
                ac_coupling_hz=acc.ac_coupling,
                # the DAQ scales by the file's value: it differs only where actual says so
                read_v_per_g=None if t.sensitivity is None else acc.sensitivity * STANDARD_GRAVITY,
            ),
            vibrometer=VibrometerParams(
                velocity_scale=vib.velocity_range * ratio,
                displacement_scale=vib.displacement_range,
                frame=vib.frame, velocity_noise_rms=vib.velocity_noise,
                read_velocity_scale=None if t.velocity_scale_ratio is None else vib.velocity_range,
            ),
            reported_latency_samples=None if t.ai_latency is None else self.daq.ai_latency,
            channel_noise={c.name: c.noise for c in self.channels
                           if c.role not in ROLE_UNITS and c.noise is not None},
            channel_gain={c.name: c.simulator_gain for c in self.channels if c.simulator_gain},
            adc=self.adc_params(),
            initial_well=self.simulator.initial_well,
            substeps=self.simulator.substeps,
            seed=self.simulator.seed,
            pace=self.simulator.pace,
            buffer_seconds=self.daq.buffer,
        )

    def backend_request(self, motor: MotorParams) -> BackendRequest:
        d = self.daq
        return BackendRequest(
            sample_rate_hz=d.sample_rate, block_size=d.block_size,
            channels=tuple(self.channel_request(c) for c in self.channels),
            ao_physical=d.ao_channel,
            ao_range_v=d.ao_range,
            ai_range_v=d.ai_range,
            ai_latency_samples=d.ai_latency,
            vibrometer_frame=self.vibrometer.frame,
            extras={"sim": self.sim_config(motor), "device": d.device, "sync": d.sync,
                    "buffer_s": d.buffer, "watchdog_s": d.watchdog},
        )

    def channel_request(self, c: ChannelSpec) -> ChannelRequest:
        """What the backend is asked for one channel: the beam's two by the vibrometer's
        ranges, the others by their sensitivity, each within the AI range."""
        d, vib = self.daq, self.vibrometer
        role = Role(c.role) if c.role in tuple(Role) else c.role
        if c.role == Role.BEAM_VELOCITY:
            scale, full = 1.0 / vib.velocity_range, \
                min(VELOCITY_OUTPUT_V, d.ai_range) * vib.velocity_range
        elif c.role == Role.BEAM_DISPLACEMENT:
            scale, full = 1.0 / vib.displacement_range, \
                min(DISPLACEMENT_OUTPUT_V, d.ai_range) * vib.displacement_range
        else:
            scale, full = c.sensitivity, d.ai_range / c.sensitivity
        return ChannelRequest(c.name, c.kind, c.physical, scale, full, c.excitation_current,
                              c.ac_coupling, role, c.unit)


def builtin_rig_path() -> Path:
    return Path(str(resources.files("rig") / "defaults" / BUILTIN_RIG))


def load_rig(path: str | Path | None = None) -> tuple[RigConfig, Document]:
    """Read and validate a rig file (the paper's rig when ``path`` is None)."""
    path = builtin_rig_path() if path is None else Path(path)
    doc = load(path)
    if not isinstance(doc.data, dict):
        raise FileError(doc.path, [(1, "", "a rig file is a mapping of keys")])
    check_spec(doc)
    return validate(RigConfig, doc), doc


def check_spec(doc: Document) -> None:
    """The ``spec`` version is checked first, before any other key (file, line, key)."""
    spec = doc.data.get("spec")
    if spec is None:
        raise FileError(doc.path, [(1, "spec", "missing: the file must start with 'spec: 1'")])
    if type(spec) is not int or spec != SPEC_VERSION:  # true and 1.0 are not a version
        raise FileError(doc.path, [(doc.line_of(("spec",)), "spec",
                                    f"version {spec!r} is not supported; this software reads "
                                    f"spec {SPEC_VERSION}")])
