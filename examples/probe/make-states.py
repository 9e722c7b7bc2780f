#!/usr/bin/env python3
"""Writes N random, valid probe rows (seeded) to stdout, for benchmarks.

    python3 examples/probe/make-states.py 1000000 > /tmp/states-1e6.csv

Ownship near the origin at 20-60 m/s; intruder 0.5-12 km away, aimed at a
point within 1.5 km of the ownship's path so that about a third of the rows
conflict within 180 s under ASTM F3442.
"""
import math
import random
import sys

COLUMNS = ("id,own_n_m,own_e_m,own_d_m,own_vn_mps,own_ve_mps,own_vd_mps,"
           "int_n_m,int_e_m,int_d_m,int_vn_mps,int_ve_mps,int_vd_mps")


def main():
    rows = int(sys.argv[1]) if len(sys.argv) > 1 else 1_000_000
    rng = random.Random(int(sys.argv[2]) if len(sys.argv) > 2 else 7)
    out = sys.stdout
    out.write(COLUMNS + "\n")
    for i in range(rows):
        own = (rng.uniform(-1e4, 1e4), rng.uniform(-1e4, 1e4), rng.uniform(-1500, -30))
        heading = rng.uniform(0, 2 * math.pi)
        speed = rng.uniform(20, 60)
        own_v = (speed * math.cos(heading), speed * math.sin(heading), rng.uniform(-3, 3))
        # Meet point ahead of the ownship, intruder arriving there at time t.
        t = rng.uniform(5, 200)
        miss = (rng.uniform(-1500, 1500), rng.uniform(-1500, 1500), rng.uniform(-200, 200))
        meet = tuple(own[k] + own_v[k] * t + miss[k] for k in range(3))
        bearing = rng.uniform(0, 2 * math.pi)
        int_speed = rng.uniform(15, 80)
        int_v = (int_speed * math.cos(bearing), int_speed * math.sin(bearing), rng.uniform(-5, 5))
        intr = tuple(meet[k] - int_v[k] * t for k in range(3))
        values = own + own_v + intr + int_v
        out.write(f"enc-{i}," + ",".join(f"{v:.2f}" for v in values) + "\n")


if __name__ == "__main__":
    main()
