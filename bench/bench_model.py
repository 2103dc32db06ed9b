"""Benchmark of the cantilever model's exact integrator (python bench/bench_model.py).

1. One figure case (Fig. 9a: stiff lever, 11.2 mm/s, 60 Pa, one grating pass) by the exact
   integrator and by solve_ivp (Radau, rtol 1e-10) in this process: wall times, their
   ratio, the largest tip-displacement difference and whether the contact events agree.
2. The world's stepping path (CantileverSimulator.advance, blocks of 1000 samples at
   200 kS/s) for the stiff lever at 11.2 mm/s and at 112 um/s, both presets, with and
   without air: simulated samples per wall second and the factor over real time (best of
   3 passes: single passes vary by +-20 % on a shared machine).
3. The same kernel interpreted (the pure path the tests compare against), for scale.

Compilation (numba, cached on disk) is done before any timing.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sim_backends.cantilever import (  # noqa: E402
    CantileverParameters,
    CantileverSimulator,
    grating_profile,
    simulate_exact,
    simulate_reference,
)

RATE_HZ = 200e3
BLOCK = 1000


def _best_of(func, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        func()
        best = min(best, time.perf_counter() - start)
    return best


def exact_vs_reference(preset: str, periods: int) -> dict:
    params = CantileverParameters.preset("stiff", preset)
    profile = grating_profile(11.2e-3, periods)
    kwargs = dict(sample_rate_hz=RATE_HZ, air_pressure_pa=60.0)
    exact = simulate_exact(params, profile, **kwargs)  # also warms up the kernel
    t_exact = _best_of(lambda: simulate_exact(params, profile, **kwargs), 20)
    start = time.perf_counter()
    reference = simulate_reference(params, profile, rtol=1e-10, **kwargs)
    t_reference = time.perf_counter() - start
    same_events = np.array_equal(exact.events.kinds, reference.events.kinds)
    return {
        "preset": preset,
        "samples": exact.t_s.size,
        "exact_s": t_exact,
        "reference_s": t_reference,
        "ratio": t_reference / t_exact,
        "max_diff_m": float(np.max(np.abs(exact.eta2_m - reference.eta2_m))),
        "same_events": same_events,
        "events": len(exact.events),
        "max_event_dt_s": float(np.max(np.abs(exact.events.times_s - reference.events.times_s)))
        if same_events and len(exact.events)
        else float("nan"),
    }


def world_rate(
    preset: str, speed_m_per_s: float, pressure_pa: float, seconds: float, repeats: int = 3
) -> dict:
    params = CantileverParameters.preset("stiff", preset)
    n = int(seconds * RATE_HZ)
    periods = int(np.ceil(n / RATE_HZ * speed_m_per_s / 2e-6)) + 1
    profile = grating_profile(speed_m_per_s, periods)
    heights = profile.height_m(np.arange(1, n + 1) / RATE_HZ)
    warm = CantileverSimulator(params, air_pressure_pa=pressure_pa)
    warm.advance(heights[:BLOCK], pressure_pa, 1 / RATE_HZ)
    out_eta2 = np.empty(BLOCK)
    out_contact = np.empty(BLOCK, dtype=bool)

    def one_pass():
        nonlocal sim
        sim = CantileverSimulator(params, air_pressure_pa=pressure_pa)
        for i in range(0, n, BLOCK):
            block = heights[i : i + BLOCK]
            if block.size == BLOCK:
                sim.advance(block, pressure_pa, 1 / RATE_HZ, out_eta2_m=out_eta2,
                            out_in_contact=out_contact)  # fmt: skip
            else:
                sim.advance(block, pressure_pa, 1 / RATE_HZ)

    sim = None
    wall = _best_of(one_pass, repeats)
    return {
        "preset": preset,
        "speed": speed_m_per_s,
        "pressure_pa": pressure_pa,
        "samples": n,
        "samples_per_s": n / wall,
        "real_time_factor": n / wall / RATE_HZ,
        "events": sim.events_total,
    }


def python_rate(preset: str) -> float:
    params = CantileverParameters.preset("stiff", preset)
    profile = grating_profile(11.2e-3, 1)
    start = time.perf_counter()
    sim = simulate_exact(params, profile, sample_rate_hz=RATE_HZ, compiled=False)
    return sim.t_s.size / (time.perf_counter() - start)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--periods", type=int, default=3, help="grating periods in part 1")
    parser.add_argument("--seconds", type=float, default=2.0, help="simulated time in part 2")
    args = parser.parse_args(argv)

    print("1. Fig. 9a case (stiff, 11.2 mm/s, 60 Pa), exact vs solve_ivp Radau rtol 1e-10")
    for preset in ("paper", "tuned"):
        r = exact_vs_reference(preset, args.periods)
        print(
            f"   {r['preset']:>5}: {r['samples']} samples; exact {r['exact_s'] * 1e3:.3f} ms, "
            f"solve_ivp {r['reference_s']:.3f} s -> {r['ratio']:.0f}x faster; "
            f"max |d eta2| {r['max_diff_m']:.2e} m; events {r['events']} "
            f"{'same' if r['same_events'] else 'DIFFERENT'} (max dt {r['max_event_dt_s']:.1e} s)"
        )
    print(f"2. world stepping, stiff lever, {RATE_HZ / 1e3:.0f} kS/s output, blocks of {BLOCK}")
    for speed in (11.2e-3, 112e-6):
        for preset in ("paper", "tuned"):
            for pressure in (0.0, 60.0):
                r = world_rate(preset, speed, pressure, args.seconds)
                print(
                    f"   {speed * 1e3:>6g} mm/s {preset:>5} {pressure:>4g} Pa: "
                    f"{r['samples_per_s'] / 1e6:6.2f} MS/s = {r['real_time_factor']:6.1f}x "
                    f"real time ({r['events']} contact events)"
                )
    for preset in ("paper", "tuned"):
        print(f"3. interpreted kernel ({preset}): {python_rate(preset) / 1e3:.1f} kS/s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
