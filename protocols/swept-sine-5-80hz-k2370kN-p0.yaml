# Resonance search on the uncompressed motor: a closed-loop sine sweep from 5 Hz to 80 Hz and
# back at 1 octave per minute, holding the base at 0.02 g. The motor is linear at this level:
# `rig analyze` fits its linear mode (Table 1: 48.2 Hz, eta 0.04) to the measured response.
spec: 1
name: swept-sine-5-80hz-k2370-p0
description: Swept sine 5-80 Hz up and down at 0.02 g, uncompressed, k_d = 2370 kN/m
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
  - swept_sine: {from: 5 Hz, to: 80 Hz, rate: 1 oct/min, direction: both, excitation: 0.02 g}
