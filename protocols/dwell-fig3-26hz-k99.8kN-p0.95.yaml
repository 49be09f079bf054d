# Fig. 3: stationary dwell at 26 Hz, spring 99.8 kN/m, preload ratio 0.95, 30.4 mN.
# (Fig. 4 states 30.4 mN; Fig. 3 states no force, and the same level is assumed.)
spec: 1
name: fig3-dwell-26hz-k99.8-p0.95
description: Dwell at 26 Hz and 30.4 mN, k_d = 99.8 kN/m, preload ratio 0.95 (Fig. 3)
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
  - loop_check: {frequency: 26 Hz, level: 0.02 g, duration: 2 s}
  - dwell: {frequency: 26 Hz, excitation: 30.4 mN, settle: 5 s, record: 10 s}
