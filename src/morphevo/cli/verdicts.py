"""``morphevo verdicts``: the computed steering verdict of every robot in a trajectory folder."""

from __future__ import annotations

import argparse
import csv
import io
import json
import math

from morphevo.study.trajectories import read_steering_folder
from morphevo.study.verdicts import CRITERIA, CRITERION_UNITS, PAPER_VERDICTS, RobotVerdict, steering_verdicts

FORMATS = ("markdown", "csv", "json")


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "verdicts", help="per robot: steered as intended, swapped, or not bounded (a computed criterion)"
    )
    parser.add_argument("traj_dir", metavar="TRAJ_DIR", help="trajectory folder (docs/steering-analysis.md)")
    parser.add_argument(
        "--criterion",
        choices=CRITERIA,
        default="lateral",
        help="deviation from the zero-gain run: final lateral offset (default), final heading, final course",
    )
    parser.add_argument("--format", choices=FORMATS, default="markdown")
    parser.set_defaults(func=run)


def _rows(verdicts: list[RobotVerdict]) -> list[dict[str, object]]:
    rows = []
    for verdict in verdicts:
        row: dict[str, object] = {"robot": verdict.robot_id, "verdict": str(verdict.verdict)}
        for gain, deviation in verdict.deviations.items():
            row[f"deviation_{gain:g}"] = None if math.isnan(deviation) else deviation
        stated = PAPER_VERDICTS.get(verdict.robot_id)
        row["paper"] = str(stated) if stated else "not named"
        rows.append(row)
    return rows


def _markdown(rows: list[dict[str, object]], unit: str) -> str:
    columns = list(rows[0])
    titles = [f"{c} ({unit})" if c.startswith("deviation_") else c for c in columns]

    def cell(value: object) -> str:
        return "n/a" if value is None else f"{value:+.3f}" if isinstance(value, float) else str(value)

    lines = ["| " + " | ".join(titles) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(cell(row[c]) for c in columns) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def run(args: argparse.Namespace) -> int:
    verdicts = steering_verdicts(read_steering_folder(args.traj_dir), args.criterion)
    rows = _rows(verdicts)
    if args.format == "json":
        print(json.dumps(rows, indent=2))
    elif args.format == "csv":
        out = io.StringIO()
        writer = csv.DictWriter(out, fieldnames=list(rows[0]), lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
        print(out.getvalue(), end="")
    else:
        print(_markdown(rows, CRITERION_UNITS[args.criterion]), end="")
    return 0
