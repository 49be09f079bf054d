# A qualification-style sine profile on the uncompressed motor: 0.2 mm peak displacement from
# 5 Hz up to the crossover, 0.05 g from there to 100 Hz (the crossover, where the two meet:
# sqrt(a / d) / 2 pi = 7.88 Hz), swept up and down once at 2 oct/min through the motor's
# resonance near 48 Hz; the acceleration piece has tighter bands (0.5 and 2 dB) than the
# protocol's (1 and 3 dB). `rig check --plot DIR` draws the profile, its bands and the drive
# the shaker model expects for it.
spec: 1
name: profile-5-100hz-k2370-p0
description: Sine profile 5-100 Hz, 0.2 mm then 0.05 g, uncompressed, k_d = 2370 kN/m
rig: rigs/harne-wang-2015.yaml
specimen:
  spring_stiffness: 2370 kN/m
  preload_ratio: 0
limits:
  base_acceleration: 1 g
  drive: 1 V
  response_velocity: 1000 mm/s
steps:
  - prompt: Mount the 2370 kN/m spring with no compression, then confirm.
  - swept_sine:
      from: 5 Hz
      to: 100 Hz
      rate: 2 oct/min
      direction: both
      profile:
        - displacement: 0.2 mm
        - {acceleration: 0.05 g, alarm_band: 0.5 dB, abort_band: 2 dB}
