# Backbone of the uncompressed motor (stiff spring, no compression): the phase held at
# resonance (-90 deg, the displacement in quadrature with the modal force) while the level is
# stepped; the frequency the lock finds at each level is the nonlinear mode's resonance.
spec: 1
name: backbone-k2370-p0
description: Backbone near 49 Hz, uncompressed, k_d = 2370 kN/m, 0.5 to 4 mN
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
  - backbone: {excitation: {from: 0.5 mN, to: 4 mN, points: 4}, frequency: 48 Hz,
               range: {from: 40 Hz, to: 60 Hz}, record: 1 s}
