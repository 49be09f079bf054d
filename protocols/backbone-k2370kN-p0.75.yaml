# Backbone of a compressed motor (preload ratio 0.75): the phase held at resonance (-90 deg)
# while the level is stepped from 0.5 to 5 mN. The compression lowers the linear resonance to
# 31.4 Hz and the same cubic stiffness bends the backbone far more than in the uncompressed
# motor (backbone-k2370kN-p0.yaml): the frequency the lock finds climbs by 9 Hz.
spec: 1
name: backbone-k2370-p0.75
description: Backbone from 31 Hz, k_d = 2370 kN/m, preload ratio 0.75, 0.5 to 5 mN
rig: rigs/harne-wang-2015.yaml
specimen:
  spring_stiffness: 2370 kN/m
  preload_ratio: 0.75
limits:
  base_acceleration: 1 g
  drive: 1 V
  response_velocity: 1000 mm/s
steps:
  - prompt: Mount the 2370 kN/m spring and set the micrometer for a preload ratio of 0.75, then confirm.
  - backbone: {excitation: {from: 0.5 mN, to: 5 mN, points: 5}, frequency: 31 Hz,
               range: {from: 20 Hz, to: 55 Hz}, record: 1 s}
