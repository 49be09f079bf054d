# Fig. 7: excitation-level sweep at 26 Hz, spring 99.8 kN/m, preload ratio 0.95.
# The base acceleration follows a 0.003 Hz triangle (one up-and-down in 333 s), 0 -> 50 mN.
spec: 1
name: fig7-26hz-k99.8-p0.95
description: Level sweep, 26 Hz, k_d = 99.8 kN/m, preload ratio 0.95 (Fig. 7)
rig: rigs/harne-wang-2015.yaml
specimen:
  spring_stiffness: 99.8 kN/m
  preload_ratio: 0.95
limits:
  base_acceleration: 2 g
  drive: 2 V
  response_velocity: 2500 mm/s
steps:
  - prompt: Mount the 99.8 kN/m spring and set the micrometer for a preload ratio of 0.95, then confirm.
  - level_sweep:
      frequency: 26 Hz
      excitation: {from: 0 mN, to: 50 mN}
      modulation: triangle
      modulation_frequency: 0.003 Hz
      cycles: 1
