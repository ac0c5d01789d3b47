"""``morphevo dose-response``: effect on the turning rate and displacement kept against the gain."""

from __future__ import annotations

import argparse
import json
import math

from morphevo.analysis.dose import dose_response, dose_to_json, plot_dose_response
from morphevo.analysis.trajectories import read_steering_folder
from morphevo.cli._common import PICTURES, output_file

FORMATS = ("markdown", "json")


GROUP = "steering study"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "dose-response",
        help="per robot and gain: effect on the course turning rate and displacement kept, with intervals",
    )
    parser.add_argument(
        "traj_dir", metavar="TRAJ_DIR", help="trajectory folder with replicates (docs/steering-analysis.md)"
    )
    parser.add_argument(
        "--out",
        type=output_file("picture", PICTURES, make_folders=True),
        metavar="PNG",
        help="also write the figure there",
    )
    parser.add_argument("--title", help="the figure's title (default: the folder's name)")
    parser.add_argument("--format", choices=FORMATS, default="markdown")
    parser.set_defaults(func=run)


def _interval(centre: float, low: float, high: float, spec: str) -> str:
    if math.isnan(centre):
        return "n/a"
    if math.isnan(low):
        return f"{centre:{spec}}"
    return f"{centre:{spec}} [{low:{spec}}, {high:{spec}}]"


def run(args: argparse.Namespace) -> int:
    data = read_steering_folder(args.traj_dir)
    results = dose_response(data)
    if args.out:
        plot_dose_response(results, args.out, args.title or data.folder.name)
    if args.format == "json":
        print(json.dumps(dose_to_json(results), indent=2))
        return 0
    lines = [
        "| robot | gain | effect (deg/s) [95% CI] | p | displacement kept [95% CI] |",
        "|---|---:|---|---:|---|",
    ]
    for result in results:
        for p in result.points:
            effect = _interval(p.effect, p.effect_low, p.effect_high, "+.2f")
            kept = _interval(p.kept, p.kept_low, p.kept_high, ".2f")
            lines.append(f"| {result.robot_id} | {p.gain:g} | {effect} | {p.p:.2g} | {kept} |")
    print("\n".join(lines))
    if args.out:
        print(f"\nfigure: {args.out}")
    return 0
