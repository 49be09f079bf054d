# The rig of Harne & Wang (2015) with two more accelerometers: one on the fixture, for control
# on several channels (a protocol's `control: {channels: [acceleration, fixture], strategy:
# ...}`), and a limit accelerometer at the beam's clamp (`control: {limit_channels: [{channel:
# clamp, ...}]}`). The simulated rig reads them at 1.25 and 1.6 times the base acceleration
# (simulator_gain: a fixture that rocks reads more at one point than at another). Otherwise as
# harne-wang-2015.yaml.
# The rig of Harne & Wang (2015): APS 400 shaker, PCB 352C33 accelerometer, Polytec OFV-3001 S /
# OFV-303 vibrometer, NI-DAQmx acquisition; the beam of Table 1. Values marked "unverified" are
# engineering guesses (no datasheet at hand): replace them with your rig's before trusting the
# simulator's shaker, and calibrate ai_latency on hardware.
spec: 1
name: harne-wang-2015-fixture
description: Compressed-beam wing motor on an APS 400 shaker (Harne & Wang 2015, Table 1)

daq:
  device: cDAQ1
  sample_rate: 4096 Hz          # an NI 9234 coerces this to 51.2 kS/s / 12 = 4266.67 S/s
  block_size: 256
  module: ni9234                # ni9234 (delta-sigma, 51.2 kHz / n) or x_series (exact rates)
  ai_latency: 40                # samples from AO to AI: delta-sigma filter delay (calibrate)
  ai_range: 5 V
  ai_bits: 24
  ao_channel: cDAQ1Mod2/ao0
  ao_range: 10 V
  sync: start_trigger           # AO armed on /cDAQ1/ai/StartTrigger
  buffer: 10 s
  queue_blocks: 4

channels:                       # any number; roles: base_acceleration, beam_velocity,
                                # beam_displacement, or a new name (with its unit)
  - name: acceleration
    role: base_acceleration
    physical: cDAQ1Mod1/ai0
    kind: iepe_accelerometer
    model: PCB 352C33
    sensitivity: 100 mV/g       # use the calibration sheet's value
    excitation_current: 2 mA    # NI 9234 IEPE supply
    ac_coupling: 0.5 Hz
    noise: 0.00015 g            # simulator: broadband resolution
  - name: velocity              # scaled by the vibrometer's velocity_range below
    role: beam_velocity
    physical: cDAQ1Mod1/ai1
  - name: displacement          # scaled by the vibrometer's displacement_range below
    role: beam_displacement
    physical: cDAQ1Mod1/ai2
  - name: fixture               # a second accelerometer, on the fixture
    role: fixture_acceleration
    unit: m/s^2
    physical: cDAQ1Mod1/ai3
    kind: iepe_accelerometer
    model: PCB 352C33
    excitation_current: 2 mA    # NI 9234 IEPE supply
    sensitivity: 100 mV/g       # use the calibration sheet's value
    noise: 0.00015 g            # simulator: broadband resolution
    simulator_gain: 1.25        # simulator: it reads the base acceleration times this
  - name: clamp                 # a limit accelerometer, at the beam's clamp
    role: fixture_acceleration
    unit: m/s^2
    physical: cDAQ1Mod1/ai4
    kind: iepe_accelerometer
    model: PCB 352C33
    excitation_current: 2 mA
    sensitivity: 100 mV/g
    noise: 0.00015 g
    simulator_gain: 1.6

vibrometer:
  resource: ASRL/dev/ttyS0::INSTR
  visa_backend: "@py"          # pyvisa-py (pip install shaker-rig[hardware]); "" for NI-VISA
  velocity_decoder: OVD-01
  velocity_range: 1000 mm/s/V   # range 4; +-5 V input -> +-5000 mm/s
  displacement_range: 5120 um/V # OVD-10 range 7; 4 mV steps of 20.48 um
  frame: lab                    # the head stands on the floor: base motion is taken out
  velocity_noise: 0.2 mm/s      # simulator (unverified)

shaker:
  model: APS 400 ELECTRO-SEIS
  armature_mass: 0.9 kg         # unverified
  fixture_mass: 1.5 kg          # unverified: bearings, micrometer, springs
  suspension_frequency: 2 Hz    # unverified
  suspension_damping: 0.3       # unverified
  force_per_volt: 50 N/V        # unverified: amplifier gain x force constant
  amplifier_bandwidth: 1000 Hz  # unverified
  amplifier_input_limit: 3 V    # unverified
  stroke: 75 mm                 # unverified: about 150 mm peak-to-peak

beam:                           # Table 1
  youngs_modulus: 180 GPa
  density: 8000 kg/m^3
  length: 147 mm
  width: 12.7 mm
  thickness: 0.508 mm
  support_mass: 32.5 g
  support_radius: 5 mm
  eta: 0.04
  eta_a: 1.0

springs: [42.1 kN/m, 99.8 kN/m, 337 kN/m, 2370 kN/m]

limits:                         # hard limits: no protocol may go beyond
  base_acceleration: 4 g
  drive: 2.5 V
  response_velocity: 3000 mm/s
  ramp_down: 1 s
  drive_hold: 1 s                 # the drive at its limit this long aborts the run
  distortion: 0.2                 # the control signal's harmonics and noise over its
                                  # fundamental (rms ratio): an alarm, held an abort

simulator:
  seed: 0
  substeps: 1
  ideal_shaker: false
  initial_well: 1
  pace: 0                       # 0: as fast as possible; 1: real time (rehearsals)
