# Band-limited random vibration of the bistable (buckled) motor: spring 42.1 kN/m, preload
# ratio 1.10, base acceleration PSD flat at 0.001 g^2/Hz from 20 to 100 Hz, rising at
# +6 dB/oct from 10 Hz and falling at -12 dB/oct to 150 Hz (0.33 g rms). The beam hops
# between its two wells under the noise; rig analyze gives the control PSD against the
# reference with its tolerance lines, and the beam's velocity and displacement PSDs.
spec: 1
name: random-10-150hz-k42.1-p1.10
description: Random 10-150 Hz, 0.33 g rms, k_d = 42.1 kN/m, preload ratio 1.10 (bistable)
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
  - random:
      profile:
        - {frequency: 10 Hz, psd: 0.00025 g^2/Hz}
        - {frequency: 20 Hz, psd: 0.001 g^2/Hz}
        - {frequency: 100 Hz, psd: 0.001 g^2/Hz}
        - {frequency: 150 Hz, slope: -12 dB/oct}
      duration: 60 s
      start: {level: -12 dB, step: 3 dB, time: 4 s}
      tolerance: 3 dB
      abort: 6 dB
      clipping: 3
