"""``morphevo cpg-sweep``: the smallest |s| that stops one Hopf oscillator, and its amplitude against s."""

from __future__ import annotations

import argparse

import numpy as np

from morphevo.brain.demo import (
    PAPER_AMPLITUDE,
    PAPER_OMEGA,
    PAPER_STOPPING_S,
    limit_cycle_amplitude,
    plot_sweep,
    stopping_threshold,
    write_csv,
)
from morphevo.cli._common import at_most, bounded, output_file
from morphevo.cli.cpg_demo import add_oscillator_arguments
from morphevo.limits import MAX_OSCILLATOR_PARAMETER, MAX_SWEEP_POINTS, MIN_OSCILLATOR_PARAMETER

GROUP = "bodies and brains"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "cpg-sweep", help="find the smallest |s| at which the oscillation of Eq. 2 stops; plot amplitude vs s"
    )
    add_oscillator_arguments(parser)
    parser.add_argument("--points", type=at_most(MAX_SWEEP_POINTS), default=81, help="s values in the sweep")
    parser.add_argument(
        "--s-max",
        type=bounded(MIN_OSCILLATOR_PARAMETER, MAX_OSCILLATOR_PARAMETER),
        help="sweep s over [-s-max, s-max] (default 2 s*)",
    )
    parser.add_argument(
        "--out-png", required=True, type=output_file("picture", (".png",)), help="plot of amplitude against s"
    )
    parser.add_argument(
        "--out-csv", type=output_file("CSV file"), help="CSV file to write (columns s,amplitude)"
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    threshold = stopping_threshold(args.omega, args.amplitude, args.lam)
    print(
        f"the oscillation stops from |s| = {threshold:.6g} "
        f"(omega = {args.omega:g}, A = {args.amplitude:g}, lambda = {args.lam:g})"
    )
    if (args.omega, args.amplitude, args.lam) == (PAPER_OMEGA, PAPER_AMPLITUDE, 0.1):
        ratio = PAPER_STOPPING_S / threshold
        print(
            f"the paper reports {PAPER_STOPPING_S:g} for these parameters ({ratio:.3g} x the value of Eq. 2)"
        )
    s_max = args.s_max or 2 * threshold
    s_values = np.linspace(-s_max, s_max, args.points)
    amplitudes = limit_cycle_amplitude(s_values, args.omega, args.amplitude, args.lam)
    plot_sweep(s_values, amplitudes, threshold, args.out_png)
    print(f"wrote {args.out_png}")
    if args.out_csv:
        write_csv(args.out_csv, "s,amplitude", [s_values, amplitudes])
        print(f"wrote {args.out_csv}")
    return 0
