# The paper's excitation-level sweep of Fig. 5d: 16 Hz, the softest spring (kappa = 0.0053),
# preload ratio 0.95, base acceleration following a 0.003 Hz triangle from 0 to 40 mN and back.
spec: 1
name: fig5d-16hz-k0053-p095
description: Level sweep at 16 Hz, 42.1 kN/m spring, preload ratio 0.95 (Fig. 5d)
rig: rigs/harne-wang-2015.yaml

specimen:
  spring_stiffness: 42.1 kN/m
  preload_ratio: 0.95

limits:
  base_acceleration: 2 g
  drive: 2 V
  response_velocity: 1500 mm/s

control:
  alarm_band: 1 dB
  abort_band: 3 dB
  hold: 0.5 s
  rate_limit: 20 dB/s

steps:
  - prompt: Mount the 42.1 kN/m spring and set the micrometer to a preload ratio of 0.95, then confirm.
  - level_sweep:
      frequency: 16 Hz
      excitation: {from: 0 mN, to: 40 mN}
      modulation: triangle
      modulation_frequency: 0.003 Hz
      cycles: 1
