"""The feedback law's constants on evolved agents (docs/goto.md, "On evolved agents"): the goto evaluation
of the same agents under the default law and under variants of it, paired.

Run, with one line per agent ``STORE EXPERIMENT ROBOT`` in ``agents.txt`` (e.g. the best member of each
repetition of ``morphevo evolve --preset targeted-amplitude-quick --body gecko --seed 1 --repetitions 3``)::

    python benchmarks/goto_law_agents.py agents.txt --law window=2 --law window=3 --law dwell=0.5

Each law is an evaluation of its own in each agent's store (resumable; stored runs are never simulated
again). Prints per agent the directions reached (of 8) by feedback under each law, then per variant the
mean, how many agents reach >= 6 and >= 7 of 8, and the mean difference of the agents' shares of runs
that reach their target against the default law with the paired Wilcoxon signed-rank test (agents whose
shares are equal under both laws are dropped, the test's default).
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np
from scipy.stats import wilcoxon

from morphevo.brain.feedback import DEFAULT_LAW, LAW_UNITS
from morphevo.errors import MorphevoError
from morphevo.goto.evaluate import GotoDesign, run_goto_eval
from morphevo.store.db import open_store

#: The baseline the variants are paired against.
DEFAULT = "default"


def parse_law(text: str) -> tuple[str, dict[str, float]]:
    """``NAME=VALUE[,NAME=VALUE]`` into its label and the constants it changes."""
    changes = {}
    for part in text.split(","):
        name, _, value = part.partition("=")
        if name not in LAW_UNITS:
            raise argparse.ArgumentTypeError(
                f"unknown law constant {name!r} (constants: {', '.join(LAW_UNITS)})"
            )
        try:
            changes[name] = float(value)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, not {value!r}") from None
    return text, changes


def read_agents(path: Path) -> list[tuple[str, str, int]]:
    """The ``STORE EXPERIMENT ROBOT`` lines of ``path`` (blank lines and ``#`` comments skipped)."""
    agents = []
    for line in path.read_text().splitlines():
        if line.strip() and not line.lstrip().startswith("#"):
            fields = line.split()
            if len(fields) != 3 or not fields[2].isdigit():
                raise ValueError(f"{path}: a line must be STORE EXPERIMENT ROBOT, not {line!r}")
            agents.append((fields[0], fields[1], int(fields[2])))
    return agents


def evaluate(agent: tuple[str, str, int], design: GotoDesign, replicates: int) -> tuple[int, float]:
    """Directions reached (of 8) by feedback and the share of runs reaching their target."""
    db, experiment, robot = agent
    store = open_store(db, create=False)
    try:
        summary = run_goto_eval(store, experiment, design=design, replicates=replicates, robots=[robot])
    finally:
        store.close()
    result = summary.results[0]
    return result.successes(result.feedback), float(result.feedback.mean())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("agents", type=Path, help="lines of STORE EXPERIMENT ROBOT")
    parser.add_argument("--law", action="append", type=parse_law, required=True, help="NAME=VALUE[,...]")
    parser.add_argument("--replicates", type=int, default=3)
    parser.add_argument("--fixed", type=float, nargs="+", default=[1.0], help="fixed-gain baselines")
    args = parser.parse_args()
    laws = [(DEFAULT, {}), *args.law]
    results = {}
    try:
        agents = read_agents(args.agents)
        designs = {
            label: GotoDesign(fixed=tuple(args.fixed), law=dataclasses.replace(DEFAULT_LAW, **changes))
            for label, changes in laws
        }
        for label, design in designs.items():
            results[label] = [evaluate(agent, design, args.replicates) for agent in agents]
    except (MorphevoError, OSError, ValueError) as exc:
        parser.exit(2, f"error: {exc}\n")
    print("agent", *(label for label, _ in laws))
    for i, (_, experiment, robot) in enumerate(agents):
        print(f"{experiment}:{robot}", *(results[label][i][0] for label, _ in laws))
    base = np.array([share for _, share in results[DEFAULT]])
    for label, _ in laws:
        reached = np.array([n for n, _ in results[label]])
        shares = np.array([share for _, share in results[label]])
        at_least = ", ".join(f">= {n}: {(reached >= n).sum()}" for n in (6, 7))
        line = f"{label}: mean {reached.mean():.2f} of 8, {at_least}"
        if label != DEFAULT:
            p = wilcoxon(shares, base).pvalue if (shares != base).any() else 1.0
            difference = shares.mean() - base.mean()
            line += f", share of runs {difference:+.3f} against {DEFAULT}, Wilcoxon p {p:.2f}"
        print(line)


if __name__ == "__main__":
    main()
