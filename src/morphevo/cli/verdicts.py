"""``morphevo verdicts``: the steering verdict of every robot in a trajectory folder.

A folder with replicates gets the statistical verdict (``morphevo.analysis.significance``): "as
intended", "swapped" or "no effect"; with ``--commands`` the command verdict
(``morphevo.analysis.commands``): "turns both ways", "one way" or "no turn", every gain a command of the
feedback. A folder with one run per gain (the paper's protocol, the published data), or any folder with
``--single-run`` (its replicate 0), gets the single-run verdict (``morphevo.analysis.verdicts``): "as
intended", "swapped" or "not bounded", and the chance test of the counts.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import io
import json
import math
from collections.abc import Sequence

from morphevo.analysis.commands import RobotCommands, command_verdicts
from morphevo.analysis.significance import ALPHA, MIN_EFFECT, RobotSignificance, steering_significance
from morphevo.analysis.trajectories import SteeringData, read_steering_folder
from morphevo.analysis.verdicts import (
    CRITERIA,
    CRITERION_UNITS,
    PAPER_VERDICTS,
    ChanceTest,
    RobotVerdict,
    Verdict,
    chance_test,
    steering_verdicts,
)
from morphevo.errors import MorphevoError

FORMATS = ("markdown", "csv", "json")
Row = dict[str, object]


GROUP = "steering study"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "verdicts",
        help="per robot: steered as intended, swapped or not (a test on replicates, or one run per gain)",
    )
    parser.add_argument("traj_dir", metavar="TRAJ_DIR", help="trajectory folder (docs/steering-analysis.md)")
    parser.add_argument(
        "--criterion",
        choices=CRITERIA,
        help="single-run verdict: deviation from the zero-gain run: final lateral offset (default), final "
        "heading, final course",
    )
    parser.add_argument(
        "--single-run",
        action="store_true",
        help="judge a replicated folder's replicate 0 by the single-run verdict (the paper's protocol)",
    )
    parser.add_argument(
        "--chance",
        action="store_true",
        help="single-run verdicts: also print the chance test (in --format json it is always there)",
    )
    parser.add_argument(
        "--commands",
        action="store_true",
        help="replicated folders: the command verdict, whether some gain turns each robot left and some "
        "right (what goto's feedback needs; docs/steering-analysis.md)",
    )
    parser.add_argument(
        "--gains",
        type=float,
        nargs="+",
        metavar="G",
        help="replicated folders: the steered gains the verdict needs (default: every steered gain)",
    )
    parser.add_argument(
        "--alpha", type=float, help=f"replicated folders: family-wise error rate (default {ALPHA})"
    )
    parser.add_argument(
        "--min-effect",
        type=float,
        help=f"replicated folders: smallest |effect|, deg/s, that counts (default {MIN_EFFECT})",
    )
    parser.add_argument("--format", choices=FORMATS, default="markdown")
    parser.set_defaults(func=run)


def _single_rows(verdicts: list[RobotVerdict]) -> list[Row]:
    rows = []
    for verdict in verdicts:
        row: Row = {"robot": verdict.robot_id, "verdict": str(verdict.verdict)}
        for gain, deviation in verdict.deviations.items():
            row[f"deviation_{gain:g}"] = None if math.isnan(deviation) else deviation
        stated = PAPER_VERDICTS.get(verdict.robot_id)
        row["paper"] = str(stated) if stated else "not named"
        rows.append(row)
    return rows


def _estimate(name: str, gain: float, value: float, low: float, high: float, p: float) -> Row:
    """The CSV cells of one gain's estimate: its value, interval and p, named by the gain."""
    return {f"{name}_{gain:g}": value, f"low_{gain:g}": low, f"high_{gain:g}": high, f"p_{gain:g}": p}


def _significance_rows(results: list[RobotSignificance]) -> list[Row]:
    """One flat row per robot (CSV): verdict, then effect, interval and p per gain, then the robot's p."""
    rows = []
    for result in results:
        row: Row = {"robot": result.robot_id, "verdict": str(result.verdict)}
        for e in result.effects:
            row |= _estimate("effect", e.gain, e.effect, e.low, e.high, e.p)
        rows.append(row | {"p": result.p, "p_holm": result.p_adjusted})
    return rows


def _significance_json(result: RobotSignificance) -> Row:
    effects = [dataclasses.asdict(e) for e in result.effects]
    return {
        "robot": result.robot_id,
        "verdict": str(result.verdict),
        "p": result.p,
        "p_holm": result.p_adjusted,
        "effects": effects,
    }


def _significance_markdown(result: RobotSignificance) -> Row:
    row: Row = {"robot": result.robot_id, "verdict": str(result.verdict), "p_holm": result.p_adjusted}
    for e in result.effects:
        row[f"gain {e.gain:g}"] = f"{e.effect:+.2f} [{e.low:+.2f}, {e.high:+.2f}] p {e.p:.2g}"
    return row


def _commands_rows(results: list[RobotCommands]) -> list[Row]:
    """One flat row per robot (CSV): verdict, left and right command, then rate, interval and p per
    command, then the robot's p."""
    rows = []
    for result in results:
        row: Row = {"robot": result.robot_id, "verdict": str(result.verdict)}
        row |= {"left": result.left, "right": result.right}
        for r in result.rates:
            row |= _estimate("rate", r.command, r.rate, r.low, r.high, r.p)
        rows.append(row | {"p": result.p, "p_holm": result.p_adjusted})
    return rows


def _commands_json(result: RobotCommands) -> Row:
    return {
        "robot": result.robot_id,
        "verdict": str(result.verdict),
        "left": result.left,
        "right": result.right,
        "p": result.p,
        "p_holm": result.p_adjusted,
        "rates": [dataclasses.asdict(r) for r in result.rates],
    }


def _commands_markdown(result: RobotCommands) -> Row:
    row: Row = {"robot": result.robot_id, "verdict": str(result.verdict)}
    row |= {"left": _command(result.left), "right": _command(result.right), "p_holm": result.p_adjusted}
    for r in result.rates:
        row[f"command {r.command:g}"] = f"{r.rate:+.2f} [{r.low:+.2f}, {r.high:+.2f}] p {r.p:.2g}"
    return row


def _command(command: float | None) -> str:
    return "none" if command is None else f"{command:g}"


def _chance_json(test: ChanceTest) -> dict[str, object]:
    return {
        "p": test.p,
        "counts": {str(v): test.counts[v] for v in Verdict},
        "expected": {str(v): test.expected[v] for v in Verdict},
    }


def _cell(column: str, value: object) -> str:
    if value is None:
        return "n/a"
    if isinstance(value, float):
        return f"{value:.2g}" if column.startswith("p") else f"{value:+.3f}"
    return str(value)


def _markdown(rows: list[Row], titles: Sequence[str]) -> str:
    lines = ["| " + " | ".join(titles) + " |", "|" + "---|" * len(titles)]
    lines += ["| " + " | ".join(_cell(c, value) for c, value in row.items()) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def _chance_markdown(test: ChanceTest) -> str:
    counts = ", ".join(f"{test.counts[v]} {v} (expected {test.expected[v]:.2f})" for v in Verdict)
    model = "fair coins for the deviations' signs, exact multinomial"
    return f"\nchance test ({model}): {counts}; p = {test.p:.3f}\n"


def _csv(rows: list[Row]) -> str:
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return out.getvalue()


def _single_run(args: argparse.Namespace, data: SteeringData) -> str:
    verdicts = steering_verdicts(data, args.criterion)
    rows = _single_rows(verdicts)
    test = chance_test(verdicts)
    if args.format == "json":
        document = {"replicates": data.replicates, "criterion": args.criterion, "robots": rows}
        return json.dumps({**document, "chance": _chance_json(test)}, indent=2) + "\n"
    if args.format == "csv":
        return _csv(rows)
    unit = CRITERION_UNITS[args.criterion]
    titles = [f"{c} ({unit})" if c.startswith("deviation_") else c for c in rows[0]]
    return _markdown(rows, titles) + (_chance_markdown(test) if args.chance else "")


def _replicated_text(
    args: argparse.Namespace, data: SteeringData, test: str, rows: tuple[list[Row], list[Row], list[Row]]
) -> str:
    """A replicated folder's verdicts in ``args.format``: ``rows`` are the robots as JSON objects, flat
    CSV rows and markdown rows (whose columns named "gain ..." or "command ..." hold a value [CI])."""
    robots, flat, markdown = rows
    if args.format == "json":
        document = {
            "replicates": data.replicates,
            "measure": "course turning rate, deg/s, left positive",
            "test": test,
            "alpha": args.alpha,
            "min_effect": args.min_effect,
            "robots": robots,
        }
        return json.dumps(document, indent=2) + "\n"
    if args.format == "csv":
        return _csv(flat)
    titles = [
        f"{c}: {'effect' if c.startswith('gain') else 'rate'} (deg/s) [CI]"
        if c.startswith(("gain", "command"))
        else c
        for c in markdown[0]
    ]
    levels = f"alpha {args.alpha:g}, minimum effect {args.min_effect:g} deg/s"
    measure = "course turning rate (deg/s, left > 0)"
    return (
        _markdown(markdown, titles)
        + f"\n{data.replicates} replicates per gain; {measure}; {test}; {levels}\n"
    )


def _replicated(args: argparse.Namespace, data: SteeringData) -> str:
    results = steering_significance(data, args.gains, alpha=args.alpha, min_effect=args.min_effect)
    rows = (
        [_significance_json(r) for r in results],
        _significance_rows(results),
        [_significance_markdown(r) for r in results],
    )
    test = "Welch's t per gain; robot p = largest over its gains, Holm-corrected across robots"
    return _replicated_text(args, data, test, rows)


def _commands(args: argparse.Namespace, data: SteeringData) -> str:
    results = command_verdicts(data, alpha=args.alpha, min_effect=args.min_effect)
    rows = (
        [_commands_json(r) for r in results],
        _commands_rows(results),
        [_commands_markdown(r) for r in results],
    )
    test = (
        "every gain a command; Student's one-sample t per command; a side's p = commands x one-sided p "
        "of its best command turning by the minimum effect; robot p = larger of the two sides', "
        "Holm-corrected across robots"
    )
    return _replicated_text(args, data, test, rows)


def _check_options(args: argparse.Namespace, single: bool) -> None:
    """Options of the other verdict than the one this folder gets are an error, not silently ignored."""
    if args.commands and single:
        raise MorphevoError(
            "--commands: the command verdict needs replicates (a folder of one run per gain, or "
            "--single-run, gets the single-run verdict)"
        )
    if args.commands and args.gains is not None:
        raise MorphevoError("--gains: the command verdict takes every gain of the folder as a command")
    if single:
        wrong = [name for name in ("gains", "alpha", "min_effect") if getattr(args, name) is not None]
        if wrong:
            options = ", ".join("--" + name.replace("_", "-") for name in wrong)
            raise MorphevoError(
                f"{options}: options of the statistical verdict of a folder with replicates, not of the "
                "single-run verdict (one run per gain, or --single-run)"
            )
        if args.chance and args.format == "csv":
            raise MorphevoError("--chance: the chance test is printed with --format markdown or json")
        args.criterion = args.criterion or "lateral"
    else:
        wrong = [
            option for option, given in (("--criterion", args.criterion), ("--chance", args.chance)) if given
        ]
        if wrong:
            raise MorphevoError(
                f"{', '.join(wrong)}: options of the single-run verdict; for a folder with replicates "
                "give --single-run to judge its replicate 0 that way"
            )
        args.alpha = ALPHA if args.alpha is None else args.alpha
        args.min_effect = MIN_EFFECT if args.min_effect is None else args.min_effect


def run(args: argparse.Namespace) -> int:
    data = read_steering_folder(args.traj_dir)
    single = data.replicates == 1 or args.single_run
    _check_options(args, single)
    if single:
        print(_single_run(args, data), end="")
    else:
        print(_commands(args, data) if args.commands else _replicated(args, data), end="")
    return 0
