# A qualification-style sine profile controlled on two accelerometers, the base's and one on
# the fixture (harne-wang-2015-fixture.yaml), on their average: 0.2 mm peak displacement from
# 5 Hz to the crossover (7.88 Hz), then 0.05 g to 100 Hz, swept up and down at 2 oct/min.
# The beam's velocity is the limit channel: the target is notched so that the beam's response
# stays at 30 mm/s through its resonance near 48 Hz.
spec: 1
name: profile-two-accelerometers-k2370-p0
description: Sine profile 5-100 Hz on the average of two accelerometers, velocity limited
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
