# Phase sweep through the fold of the uncompressed motor at 5 mN: the phase of the displacement
# against the modal force stepped from -10 to -170 deg at a held level. The exact frequency
# response overhangs between 51.09 and 52.24 Hz; its middle branch (about -100 to -145 deg),
# which no fixed-frequency test can hold, is measured here under phase control. Needs the short
# loop of harne-wang-2015-fast-loop.yaml (`rig check` refuses it on the default rig).
spec: 1
name: phase-sweep-k2370-p0
description: Phase sweep through the fold near 52 Hz, uncompressed, k_d = 2370 kN/m, 5 mN
rig: rigs/harne-wang-2015-fast-loop.yaml
specimen:
  spring_stiffness: 2370 kN/m
  preload_ratio: 0
limits:
  base_acceleration: 1 g
  drive: 1 V
  response_velocity: 1000 mm/s
steps:
  - prompt: Mount the 2370 kN/m spring with no compression, then confirm.
  - phase_sweep: {excitation: 5 mN, frequency: 50 Hz, range: {from: 35 Hz, to: 70 Hz},
                  phase: {from: -10 deg, to: -170 deg, points: 17}, record: 1 s}
