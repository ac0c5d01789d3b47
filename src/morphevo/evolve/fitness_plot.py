"""The paper's Fig. 5: per generation, the max and the mean fitness of the population, mean +- std over
the repetitions of an experiment. Built on ``matplotlib.figure.Figure`` (no pyplot, no display)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator
from sqlalchemy.orm import Session

from morphevo.errors import MorphevoError
from morphevo.store.db import population_fitness
from morphevo.store.schema import Experiment


@dataclass(frozen=True)
class FitnessCurves:
    """Per repetition and generation, the population's max and mean fitness, (repetitions, generations).

    NaN where a repetition has not reached a generation yet (an interrupted run).
    """

    name: str
    maximum: np.ndarray
    mean: np.ndarray


def fitness_curves(session: Session, experiment: Experiment) -> FitnessCurves:
    """The fitness curves of every repetition of ``experiment``."""
    rows = population_fitness(session, experiment.id)
    if not rows:
        raise MorphevoError(
            f"experiment {experiment.name!r} (id {experiment.id}) has no committed generation"
        )
    shape = (max(r for r, *_ in rows) + 1, max(g for _, g, *_ in rows) + 1)
    maximum, mean = np.full(shape, np.nan), np.full(shape, np.nan)
    for r, g, best, average in rows:
        maximum[r, g], mean[r, g] = best, average
    return FitnessCurves(experiment.name, maximum, mean)


def plot_fitness(curves: Sequence[FitnessCurves], path: str | Path) -> Figure:
    """Fig. 5: a panel per experiment, max and mean fitness (mean +- std over repetitions) per generation."""
    fig = Figure(figsize=(5.0 * len(curves), 3.6), layout="constrained")
    axes = fig.subplots(1, len(curves), sharey=True, squeeze=False)[0]
    for ax, c in zip(axes, curves, strict=True):
        generations = np.arange(c.maximum.shape[1])
        for values, label, colour in ((c.maximum, "max", "tab:red"), (c.mean, "mean", "tab:blue")):
            centre, spread = np.nanmean(values, axis=0), np.nanstd(values, axis=0)
            ax.plot(generations, centre, color=colour, label=f"{label} fitness")
            ax.fill_between(
                generations, centre - spread, centre + spread, color=colour, alpha=0.25, linewidth=0
            )
        ax.set(title=f"{c.name} ({c.maximum.shape[0]} repetitions)", xlabel="generation")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("fitness: xy displacement (m)")
    axes[0].legend(loc="upper left")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return fig
