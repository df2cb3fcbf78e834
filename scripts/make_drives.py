#!/usr/bin/env python3
"""Writes the two held-out drive files in tests/data/drives/ (t,a_long,a_lat; s and m/s²).

They are synthetic, made by this script and not by the table training's generator
(mca-codegen's `training`), so no table was built from them. Both are sampled irregularly
around 10 Hz with sensor noise, as CAN-bus logs are:

- city.csv (180 s): stop-and-go at up to 50 km/h, right-angle turns (radius 12-20 m),
  a roundabout, braking to a stop at lights.
- highway.csv (180 s): 120 km/h cruise, lane changes (2 m/s² peak, 4-5 s), an overtaking
  acceleration, and one emergency brake at -7 m/s².

Run: python3 scripts/make_drives.py (deterministic: fixed seed).
"""
import math
import random

random.seed(20261216)


def sample_times(duration, rate=10.0):
    t, out = 0.0, []
    while t <= duration:
        out.append(t)
        t += (1.0 / rate) * random.uniform(0.7, 1.3)
    return out


def smooth(x, t0, t1):
    """0 before t0, 1 after t1, a raised cosine between."""
    if x <= t0:
        return 0.0
    if x >= t1:
        return 1.0
    return 0.5 - 0.5 * math.cos(math.pi * (x - t0) / (t1 - t0))


def bump(x, t0, t1):
    return math.sin(math.pi * (x - t0) / (t1 - t0)) ** 2 if t0 <= x <= t1 else 0.0


def city(t):
    # (start, end, a_long) phases and (start, end, lateral peak) turns.
    phases = [(2, 9, 1.8), (20, 25, -2.6), (30, 37, 2.0), (52, 55, -1.5), (60, 64, 1.2),
              (78, 84, -2.8), (95, 101, 2.2), (118, 122, -2.0), (126, 131, 1.6),
              (150, 157, -3.0), (165, 170, 1.5)]
    turns = [(12, 16, 3.2), (40, 44, -2.8), (66, 76, 2.4), (104, 108, -3.4), (135, 140, 3.0)]
    a_long = sum(a * bump(t, s, e) for s, e, a in phases)
    a_lat = sum(a * (bump(t, s, e) if e - s < 8 else smooth(t, s, s + 2) * (1 - smooth(t, e - 2, e)))
                for s, e, a in turns)
    return a_long, a_lat


def highway(t):
    changes = [(15, 19.5, 1), (40, 44, -1), (70, 75, 1), (76, 80, -1), (120, 124.5, 1), (150, 154, -1)]
    a_lat = sum(2.0 * d * math.sin(2 * math.pi * (t - s) / (e - s)) * (s <= t <= e) for s, e, d in changes)
    a_long = 1.2 * bump(t, 66, 80) - 0.3 * bump(t, 90, 100) - 7.0 * bump(t, 131, 134.5) \
        + 1.5 * bump(t, 136, 146)
    return a_long, a_lat


for name, fn in [("city", city), ("highway", highway)]:
    with open(f"tests/data/drives/{name}.csv", "w") as f:
        f.write("t,a_long,a_lat,speed_kmh\n")
        speed = 0.0 if name == "city" else 120.0
        last = 0.0
        for t in sample_times(180.0):
            a_long, a_lat = fn(t)
            speed = max(0.0, speed + 3.6 * a_long * (t - last))
            last = t
            noise = lambda: random.gauss(0.0, 0.05)
            f.write(f"{t:.3f},{a_long + noise():.4f},{a_lat + noise():.4f},{speed:.1f}\n")
