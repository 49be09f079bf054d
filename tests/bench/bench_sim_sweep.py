"""Benchmark (issue 2): one 333.3 s open-loop triangular level sweep through the whole simulated
chain at 4096 S/s (coerced to 4266.67 S/s by the NI 9234-like ADC), read in blocks of 256.

Prints wall time, real-time factor, the ratio against scipy's solve_ivp on the same trajectory
at equal accuracy, and the memory peak for two sweep lengths (it must not grow with length).
Run: ``python tests/bench/bench_sim_sweep.py``. Not a timed test.
"""

from __future__ import annotations

import math
import time
import tracemalloc

import numpy as np
from scipy.integrate import solve_ivp

from drivers.base import BackendRequest
from rig.control.synthesis import sine
from rig.offline.simulate import simulated_shaker_model
from sim.acquisition import acquire
from sim.backend import SimBackend
from sim.config import SimConfig
from sim.motor import paper_motor
from sim.plant import STATE_SIZE, advance, plant_vector
from sim.shaker import ShakerParams

F_HZ = 16.0
F_MAX = 40e-3
MOD_HZ = 0.003
BLOCK = 256
MOTOR = paper_motor(kappa=0.0053, preload_ratio=0.95)


def triangle(t):
    """0 -> 1 -> 0 over one modulation period."""
    ph = (t * MOD_HZ) % 1.0
    return 1.0 - abs(2.0 * ph - 1.0)


def drive_block(start, n, rate, volts_per_newton):
    """Open-loop drive: the triangle's value at the block's ends, linear inside the block."""
    a0, a1 = (F_MAX * volts_per_newton * triangle(i / rate) for i in (start, start + n))
    return sine(start, n, rate, F_HZ, a0, a1)


def simulated_rig(ideal=False):
    """The simulated rig of the sweep, its actual rate and the drive's volts per newton."""
    cfg = SimConfig(motor=MOTOR, shaker=ShakerParams(ideal=ideal))
    b = SimBackend(cfg, BackendRequest(sample_rate_hz=4096.0, block_size=BLOCK))
    gain = simulated_shaker_model(cfg).gain_magnitude(F_HZ)
    return b, b.info.sample_rate_hz, 1.0 / (MOTOR.participation * gain)


def sweep(duration_s, *, ideal=False):
    b, rate, vpn = simulated_rig(ideal)
    total = int(duration_s * rate) // BLOCK * BLOCK
    t0 = time.perf_counter()
    b.start(drive_block(0, BLOCK, rate, vpn))
    peaks = np.empty(total // BLOCK)
    for k in range(total // BLOCK):
        b.write(drive_block((k + 1) * BLOCK, BLOCK, rate, vpn))
        peaks[k] = b.read(BLOCK).data[1, -1]
    b.stop()
    return time.perf_counter() - t0, total / rate, float(np.max(np.abs(peaks)))


def kernel_only(duration_s, rate=51200 / 12):
    p = plant_vector(MOTOR, ShakerParams(ideal=True), rate, 1)
    st = np.zeros(STATE_SIZE)
    out = np.empty((5, BLOCK))
    vpn = 1.0 / (MOTOR.participation * 9.80665)
    total = int(duration_s * rate) // BLOCK * BLOCK
    t0 = time.perf_counter()
    for k in range(total // BLOCK):
        advance(st, drive_block(k * BLOCK, BLOCK, rate, vpn), p, 1, out)
    return time.perf_counter() - t0, st


def rig_call_only(duration_s):
    """The simulated rig's one compiled call a block (plant, sensors, ADC, latency line) on
    drive blocks synthesised and noise drawn beforehand: its time with no Python around it."""
    b, rate, vpn = simulated_rig()
    blocks = int(duration_s * rate) // BLOCK
    drives = [drive_block(k * BLOCK, BLOCK, rate, vpn) for k in range(blocks)]
    noise = np.random.default_rng(0).standard_normal((2, blocks * BLOCK))
    b.start(drives[0])
    state, sstate = b._state, b._sstate
    ring, ring_flags, ring_pos = b._ring, b._ring_flags, b._ring_pos
    phys, out = np.empty((5, BLOCK)), np.empty((3, BLOCK))
    flags, block_flags = np.empty((3, BLOCK), dtype=np.uint8), np.zeros(3, dtype=np.uint8)
    t0 = time.perf_counter()
    for k, d in enumerate(drives):
        acquire(state, d, b._plant, 1, phys, b._sensors, sstate,
                noise[:, k * BLOCK:(k + 1) * BLOCK], 0, ring, ring_flags, ring_pos, out, flags,
                block_flags)
    return time.perf_counter() - t0


def noise_only(duration_s, rate=51200 / 12):
    """The sensors' standard normal draws of a sweep (two rows a sample, numpy's PCG64 as the
    simulated rig seeds it), drawn as it draws them: in chunks of 65536 a row."""
    rng = np.random.default_rng(0)
    total = int(duration_s * rate) // BLOCK * BLOCK
    out = np.empty(1 << 16)
    t0 = time.perf_counter()
    for _ in range(2 * math.ceil(total / out.size)):
        rng.standard_normal(out=out)
    return time.perf_counter() - t0


def synthesis_only(duration_s, rate=51200 / 12):
    vpn = 1.0 / (MOTOR.participation * 9.80665)
    total = int(duration_s * rate) // BLOCK * BLOCK
    t0 = time.perf_counter()
    for k in range(total // BLOCK):
        drive_block(k * BLOCK, BLOCK, rate, vpn)
    return time.perf_counter() - t0


def scipy_sweep(duration_s, rtol):
    c = MOTOR.coefficients()
    w = MOTOR.omega_from_hz(F_HZ)
    zmax = MOTOR.z_from_force(F_MAX)
    w0 = MOTOR.omega0

    def f(tau, y):
        t = tau / w0
        z = -zmax * triangle(t)
        g, gp = y
        return [gp, z * math.cos(w * tau) - c.eta * gp - c.eta_a * gp * abs(gp) - c.a * g
                - c.b * g**3]

    t0 = time.perf_counter()
    sol = solve_ivp(f, (0, duration_s * w0), [0.0, 0.0], method="DOP853", rtol=rtol,
                    atol=rtol * 1e-3)
    return time.perf_counter() - t0, sol.y[:, -1]


def memory_peak(duration_s):
    tracemalloc.start()
    sweep(duration_s)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak


def main():
    sweep(1.0)  # compile (numba caches to disk; the first run of a fresh clone compiles)
    duration = 1 / MOD_HZ
    wall, sim_s, peak_v = sweep(duration)
    print(f"whole chain: {sim_s:.1f} s of rig time in {wall:.3f} s wall: "
          f"{sim_s / wall:.0f}x real time (target >= 3000x, i.e. <= {sim_s / 3000:.3f} s "
          f"(issue 14; issue 2's was 1000x): {sim_s / wall / 3000:.2f} of it)")
    print(f"  peak beam velocity seen {peak_v * 1e3:.0f} mm/s")
    kernel_only(1.0)  # compile (or load) the kernel outside the timing
    kwall, kstate = kernel_only(duration)
    print(f"plant kernel alone, the drive's synthesis included: {kwall:.3f} s "
          f"({sim_s / kwall:.0f}x real time)")
    rig_call_only(1.0)  # compile (or load) the rig's call outside the timing
    call = min(rig_call_only(duration) for _ in range(3))
    noise = min(noise_only(duration) for _ in range(3))
    synth = min(synthesis_only(duration) for _ in range(3))
    floor = call + noise + synth
    print(f"the floor with no Python around them, each part timed alone: the rig's compiled "
          f"call (plant, sensors, ADC, latency line) {call:.3f} s + the sensors' noise draws "
          f"{noise:.3f} s + the drive's synthesis {synth:.3f} s = {floor:.3f} s: at most "
          f"{sim_s / floor:.0f}x real time; the Python around them "
          f"{(wall - floor) / round(sim_s * 51200 / 12 / BLOCK) * 1e6:.1f} us a block")
    # Equal accuracy, measured over the first 60 s of this sweep (velocity, max error over the
    # last second relative to its peak): the kernel at 1 RK4 step per sample is within 3.5e-5
    # of itself at 16 steps; DOP853 at rtol 1e-5 is within 2.0e-4 of itself at rtol 1e-12 and
    # at rtol 1e-6 within 2.6e-6. rtol 1e-6 is the loosest DOP853 setting at least as accurate.
    iwall, _ = scipy_sweep(duration, 1e-6)
    print(f"solve_ivp DOP853 rtol=1e-6 on eq 4.10, same sweep: {iwall:.2f} s")
    print(f"ratio solve_ivp / whole chain: {iwall / wall:.0f}x (target >= 30x); "
          f"solve_ivp / kernel: {iwall / kwall:.0f}x")
    short, full = memory_peak(duration / 10), memory_peak(duration)
    print(f"memory peak (tracemalloc): {short / 1e6:.2f} MB for a {duration / 10:.0f} s sweep, "
          f"{full / 1e6:.2f} MB for {duration:.0f} s: ratio {full / short:.2f} (flat = 1)")


if __name__ == "__main__":
    main()
