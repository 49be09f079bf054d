# Fig. 5: excitation-level sweep at 16 Hz, spring 42.1 kN/m, preload ratio 1.10.
# The base acceleration follows a 0.003 Hz triangle (one up-and-down in 333 s), 0 -> 40 mN.
spec: 1
name: fig5-16hz-k42.1-p1.10
description: Level sweep, 16 Hz, k_d = 42.1 kN/m, preload ratio 1.10 (Fig. 5)
rig: rigs/harne-wang-2015.yaml
specimen:
  spring_stiffness: 42.1 kN/m
  preload_ratio: 1.10
limits:
  base_acceleration: 2 g
  drive: 2 V
  response_velocity: 2500 mm/s
steps:
  - prompt: Mount the 42.1 kN/m spring and set the micrometer for a preload ratio of 1.10, then confirm.
  - level_sweep:
      frequency: 16 Hz
      excitation: {from: 0 mN, to: 40 mN}
      modulation: triangle
      modulation_frequency: 0.003 Hz
      cycles: 1
