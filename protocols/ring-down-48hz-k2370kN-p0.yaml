# Ring-down of the uncompressed motor for its viscous loss (the paper's log-decrement method):
# a dwell near the natural frequency (48.2 Hz), the drive switched off in 20 ms, the free decay
# recorded. With the stiff spring and no compression the motor is linear at this level.
spec: 1
name: ring-down-48hz-k2370-p0
description: Ring-down near 48 Hz, uncompressed, k_d = 2370 kN/m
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
  - ring_down: {frequency: 48 Hz, excitation: 2 mN, settle: 3 s, ramp_off: 0.02 s, record: 3 s}
