# Phase sweep through the fold of a compressed motor (preload ratio 0.75) at 2 mN: the phase of
# the displacement against the modal force stepped from -10 to -170 deg at a held level. The
# compression lowers the linear resonance to 31.4 Hz and makes the same cubic stiffness count
# for more: at 2 mN the frequency response already overhangs (about 33.6 to 33.9 Hz), and its
# middle branch, which no fixed-frequency test can hold, is measured here under phase control.
# At the upper levels of the paper's sweeps (which reach 50 mN) that branch leaves a fixed
# frequency far faster (by the slow flow, 14 1/s at 5 mN) than a loop at 4096 S/s can follow,
# and `rig check` refuses them. Needs the short loop of harne-wang-2015-fast-loop.yaml.
spec: 1
name: phase-sweep-k2370-p0.75
description: Phase sweep through the fold near 33 Hz, k_d = 2370 kN/m, preload ratio 0.75, 2 mN
rig: rigs/harne-wang-2015-fast-loop.yaml
specimen:
  spring_stiffness: 2370 kN/m
  preload_ratio: 0.75
limits:
  base_acceleration: 1 g
  drive: 1 V
  response_velocity: 1000 mm/s
steps:
  - prompt: Mount the 2370 kN/m spring and set the micrometer for a preload ratio of 0.75, then confirm.
  - phase_sweep: {excitation: 2 mN, frequency: 30 Hz, range: {from: 20 Hz, to: 45 Hz},
                  phase: {from: -10 deg, to: -170 deg, points: 17}, record: 1 s}
