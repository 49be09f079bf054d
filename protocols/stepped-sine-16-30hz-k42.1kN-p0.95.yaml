# Stepped sine at a fixed level across the paper's frequencies: the response at 10 mN from
# 16 to 30 Hz, each frequency settled and recorded, the drive ramped to zero between them.
spec: 1
name: stepped-16-30hz-k42.1-p0.95
description: Stepped sine 16-30 Hz at 10 mN, k_d = 42.1 kN/m, preload ratio 0.95
rig: rigs/harne-wang-2015.yaml
specimen:
  spring_stiffness: 42.1 kN/m
  preload_ratio: 0.95
limits:
  base_acceleration: 2 g
  drive: 2 V
  response_velocity: 2500 mm/s
steps:
  - prompt: Mount the 42.1 kN/m spring and set the micrometer for a preload ratio of 0.95, then confirm.
  - stepped_sine:
      frequencies: [16 Hz, 18 Hz, 20 Hz, 22 Hz, 24 Hz, 26 Hz, 28 Hz, 30 Hz]
      excitation: 10 mN
      settle: 3 s
      record: 4 s
