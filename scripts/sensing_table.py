#!/usr/bin/env python3
"""The README's sensing table from Monte Carlo folders.

Usage: scripts/sensing_table.py DIR...  (each DIR holds a summary.json of
`wellclear mc --sensor S --uncertainty U --out DIR`). Prints one Markdown
row per (folder, shape) with the NMAC and ASTM F3442 risk ratios and their
95 % intervals, the unnecessary-maneuver rate and the mean and median cost,
and whether the sensor's targets are met (cooperative: NMAC <= 0.18 and
LoWC <= 0.4; non-cooperative: <= 0.3 and <= 0.5).
"""
import json
import sys

COOPERATIVE = {"adsb"}


def ratio(rate):
    if rate["ratio"] is None:
        return "-", None
    lo, hi = rate["ci95"]
    return f"{rate['ratio']:.3f} [{lo:.3f}, {hi:.3f}]", rate["ratio"]


def sensors_of(config):
    sensors = config.get("sensors") or []
    return "+".join(s["kind"] for s in sensors) or "paper"


def main(folders):
    print("| sensor | uncertainty | shape | NMAC RR [95 % CI] | F3442 LoWC RR [95 % CI] | unnecessary | mean cost | median cost | targets met |")
    print("|---|---|---|---|---|---|---|---|---|")
    for folder in folders:
        with open(f"{folder}/summary.json") as f:
            summary = json.load(f)
        config = summary["config"]
        sensor = sensors_of(config)
        mode = config["uncertainty"]["mode"]
        cooperative = all(k in COOPERATIVE for k in sensor.split("+"))
        nmac_target, lowc_target = (0.18, 0.4) if cooperative else (0.3, 0.5)
        for c in summary["configurations"]:
            nmac_text, nmac = ratio(c["by_standard"]["nmac"])
            lowc_text, lowc = ratio(c["by_standard"]["astm-f3442"])
            met = nmac is not None and lowc is not None and nmac <= nmac_target and lowc <= lowc_target
            unnecessary = c["unnecessary_maneuver_rate"]
            print(
                f"| {sensor} | {mode} | {c['shape']} | {nmac_text} | {lowc_text} | "
                f"{'-' if unnecessary is None else f'{unnecessary:.3f}'} | "
                f"{c['mean_cost']:.1f} | {c['median_cost']:.2f} | {'yes' if met else 'no'} |"
            )


if __name__ == "__main__":
    main(sys.argv[1:])
