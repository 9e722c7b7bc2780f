#!/usr/bin/env python3
"""Where a sensor falls short: the NMACs it lets through that the paper's
sensor (every intruder, exact velocity, any range) avoids.

Usage: scripts/sensing_shortfall.py PAPER_DIR DIR...  (folders of
`wellclear mc --sensor S --out DIR` over the same encounters; `--shape
ellipsoid,sphere` as by default). For each folder and shape, counts the
encounters with an NMAC under the sensor but none under the paper sensor,
and splits them by what went wrong: no maneuver at all (the intruder was
never tracked as a threat in time), a first maneuver more than 5 s later
than the paper sensor's, or a maneuver in time that still failed; and by
the intruder's approach angle (0° head-on, 180° from behind, either side).
Prints a Markdown table.
"""
import csv
import sys

LATE_S = 5.0
SECTORS = [(0, 30), (30, 60), (60, 110), (110, 180)]


def load(folder):
    with open(f"{folder}/encounters.csv", newline="") as f:
        return {row["index"]: row for row in csv.DictReader(f)}


def sector(approach_deg):
    angle = abs((float(approach_deg) + 180.0) % 360.0 - 180.0)
    for lo, hi in SECTORS:
        if angle <= hi:
            return f"{lo}–{hi}°"
    return "?"


def main(paper_folder, folders):
    paper = load(paper_folder)
    names = [f"{lo}–{hi}°" for lo, hi in SECTORS]
    print("| sensor | shape | NMACs the paper sensor avoids | no maneuver | maneuver > 5 s late | maneuver in time | by approach angle " + " / ".join(names) + " |")
    print("|---|---|---|---|---|---|---|")
    for folder in folders:
        runs = load(folder)
        for shape in ("ellipsoid", "sphere"):
            counts = {"none": 0, "late": 0, "in time": 0}
            by_sector = {n: 0 for n in names}
            total = 0
            for index, row in runs.items():
                base = paper.get(index)
                if base is None or row.get(f"{shape}_violated_nmac") != "true":
                    continue
                if base[f"{shape}_violated_nmac"] != "false":
                    continue
                total += 1
                first = row[f"{shape}_first_maneuver_s"]
                first_paper = base[f"{shape}_first_maneuver_s"]
                if first == "":
                    counts["none"] += 1
                elif first_paper != "" and float(first) > float(first_paper) + LATE_S:
                    counts["late"] += 1
                else:
                    counts["in time"] += 1
                by_sector[sector(row["approach_deg"])] += 1
            label = folder.rstrip("/").split("/")[-1]
            sectors = " / ".join(str(by_sector[n]) for n in names)
            print(f"| {label} | {shape} | {total} | {counts['none']} | {counts['late']} | {counts['in time']} | {sectors} |")


if __name__ == "__main__":
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2:])
