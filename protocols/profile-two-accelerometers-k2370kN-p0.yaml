# A qualification-style sine profile controlled on two accelerometers, the base's and one on
# the fixture (harne-wang-2015-fixture.yaml), on their average: 0.2 mm peak displacement from
# 5 Hz to the crossover (7.88 Hz), then 0.05 g to 100 Hz, swept up and down at 2 oct/min.
# The clamp's accelerometer is the limit channel (0.065 g up to 20 Hz, 0.08 g from 30 Hz: it
# reads 1.6 times the base on the simulated rig, so it notches the target from about 7 to 30 Hz),
# and the beam's velocity is held at most at 30 mm/s through its resonance near 48 Hz.
spec: 1
name: profile-two-accelerometers-k2370-p0
description: Sine profile 5-100 Hz on the average of two accelerometers, two limits
rig: rigs/harne-wang-2015-fixture.yaml
specimen:
  spring_stiffness: 2370 kN/m
  preload_ratio: 0
limits:
  base_acceleration: 1 g
  drive: 1 V
  response_velocity: 1000 mm/s
control:
  channels: [acceleration, fixture]
  strategy: average
  response_limit: {velocity: 30 mm/s}
  limit_channels:
    - channel: clamp
      profile: [{frequency: 20 Hz, limit: 0.065 g}, {frequency: 30 Hz, limit: 0.08 g}]
steps:
  - prompt: Mount the 2370 kN/m spring with no compression and both accelerometers, then confirm.
  - swept_sine:
      from: 5 Hz
      to: 100 Hz
      rate: 2 oct/min
      direction: both
      profile:
        - displacement: 0.2 mm
        - acceleration: 0.05 g
