"""``morphevo cpg-demo``: one Hopf oscillator with a timed sensory input window (paper Figs. 1-3)."""

from __future__ import annotations

import argparse
import math

from morphevo.brain.cpg import DYNAMICS
from morphevo.brain.demo import (
    DEMO_DEFAULTS,
    PAPER_AMPLITUDE,
    PAPER_OMEGA,
    plot_oscillation,
    run_oscillator,
    write_csv,
)
from morphevo.cli._common import finite_float, output_file, positive_float, seconds
from morphevo.limits import MAX_DURATION, MAX_OSCILLATOR_STEPS

#: Said in the help of an option whose default depends on --dynamics.
_BY_DYNAMICS = " (default: the paper's Fig. 1 value; with --dynamics paper-code the authors')"


def add_oscillator_arguments(parser: argparse.ArgumentParser, *, by_dynamics: bool = False) -> None:
    """The oscillator's parameters, defaulting to the paper's Fig. 1 example (time in seconds), or with
    ``by_dynamics`` to ``DEMO_DEFAULTS`` of the chosen ``--dynamics``."""
    note = _BY_DYNAMICS if by_dynamics else ""
    omega, amplitude = (None, None) if by_dynamics else (PAPER_OMEGA, PAPER_AMPLITUDE)
    parser.add_argument("--omega", type=finite_float, default=omega, help=f"intrinsic frequency, rad/s{note}")
    parser.add_argument("--amplitude", type=finite_float, default=amplitude, help=f"amplitude A{note}")
    parser.add_argument("--lam", type=finite_float, default=0.1, help="sensory input coefficient lambda")


GROUP = "bodies and brains"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "cpg-demo", help="one Hopf oscillator (Eq. 2) with sensory input s on during [t-on, t-off)"
    )
    parser.add_argument(
        "--dynamics", choices=DYNAMICS, default="continuous", help="Eq. 2 in seconds or the authors' map"
    )
    add_oscillator_arguments(parser, by_dynamics=True)
    parser.add_argument("--x0", type=finite_float, help=f"x at t = 0{_BY_DYNAMICS}")
    parser.add_argument("--y0", type=finite_float, help=f"y at t = 0{_BY_DYNAMICS}")
    parser.add_argument("--s", type=finite_float, default=0.0, help="sensory input during the window")
    parser.add_argument("--t-on", type=finite_float, default=6.0, help="input window start, s")
    parser.add_argument("--t-off", type=finite_float, default=14.0, help="input window end, s")
    parser.add_argument(
        "--duration", type=seconds(), default=30.0, help=f"length of the run, s (at most {MAX_DURATION:g})"
    )
    parser.add_argument(
        "--dt",
        type=positive_float,
        help=f"RK4 step, s (default 0.01); with paper-code the tick (default 0.05); "
        f"at most {MAX_OSCILLATOR_STEPS:,} steps",
    )
    parser.add_argument(
        "--out-csv", required=True, type=output_file("CSV file"), help="CSV file to write (columns t,x,y)"
    )
    parser.add_argument("--out-png", type=output_file("picture", (".png",)), help="plot to write")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    defaults = DEMO_DEFAULTS[args.dynamics]
    for name, default in (("omega", "omega"), ("amplitude", "amplitude"), ("x0", "start"), ("y0", "start")):
        if getattr(args, name) is None:
            setattr(args, name, defaults[default])
    if args.dt is None:
        args.dt = defaults["dt"]
    oscillation = run_oscillator(
        args.omega,
        args.amplitude,
        args.x0,
        args.y0,
        s=args.s,
        lam=args.lam,
        t_on=args.t_on,
        t_off=args.t_off,
        duration=args.duration,
        dt=args.dt,
        dynamics=args.dynamics,
    )
    write_csv(args.out_csv, "t,x,y", [oscillation.t, oscillation.x, oscillation.y])
    radius = math.hypot(oscillation.x[-1], oscillation.y[-1])
    end = oscillation.t[-1]
    print(f"wrote {args.out_csv}: {len(oscillation.t)} samples; radius at t = {end:g}: {radius:.6g}")
    if args.out_png:
        title = (
            f"{args.dynamics}: omega = {args.omega:g}, A = {args.amplitude:g}, s = {args.s:g}, "
            f"lambda = {args.lam:g}"
        )
        plot_oscillation(oscillation, args.out_png, t_on=args.t_on, t_off=args.t_off, title=title)
        print(f"wrote {args.out_png}")
    return 0
