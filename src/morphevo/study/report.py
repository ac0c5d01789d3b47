"""The study's report: one self-contained HTML page of the whole study, from the store alone.

Per experiment: its settings, Fig. 5 (fitness), the chosen agents (Figs. 8-9, bodies drawn), then per
steering setup (input hinge, physics, duration) Fig. 6 (s over time), Figs. 10/12 (paths, theta),
Figs. 11/13 (per-robot correlations), Table I (numeric gain encoding, bootstrap intervals, robots
used) and the computed verdicts. The steering runs go through the analysis of the published data:
they are exported as a trajectory folder (kept in the output folder) and read back with
``read_steering_folder``. A part whose data are not there yet (no choice, no steering runs, gains
without 0 or without both signs) says so. The PNGs stay next to the page, in one folder per experiment.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure as MplFigure
from sqlalchemy import select
from sqlalchemy.orm import Session
from tqdm import tqdm

from morphevo import __version__
from morphevo.body.draw import draw_body
from morphevo.errors import MorphevoError
from morphevo.evolve.fitness_plot import fitness_curves, plot_fitness
from morphevo.genome.genome import develop
from morphevo.genome.serialize import genome_from_dict
from morphevo.store.db import Store, find_experiment
from morphevo.store.db import experiments as all_experiments
from morphevo.store.schema import ChosenAgent, Experiment, SteeringRun
from morphevo.study.choose import chosen_agents
from morphevo.study.figures import plot_cascade, plot_paths, plot_robot_correlations, plot_sensory_input
from morphevo.study.html import Figure, Section, Table, write_page
from morphevo.study.statistics import (
    METRIC_LABELS,
    CascadeTable,
    cascade_caption,
    cascade_rows,
    correlation_cascade,
)
from morphevo.study.steer import SteeringSetup, export_runs, stored_runs
from morphevo.study.trajectories import FILE_SUFFIX, SteeringData, read_steering_folder
from morphevo.study.verdicts import CRITERION_UNITS, steering_verdicts

#: Bodies per row of the chosen-bodies figure.
BODIES_PER_ROW = 5
#: Bootstrap resamples of Table I's intervals.
N_BOOTSTRAP = 1000


def _settings_section(experiment: Experiment) -> Section:
    rows = [[key, str(value)] for key, value in experiment.settings.items()]
    rows += [["seed", str(experiment.seed)], ["code version", experiment.code_version]]
    physics = experiment.settings.get("physics", "paper")
    return Section(
        f"{experiment.name}: settings",
        [f"Experiment id {experiment.id}. Evolution ran in physics preset {physics!r}."],
        [Table(["setting", "value"], rows)],
    )


def _fitness_section(session: Session, experiment: Experiment, folder: Path) -> Section:
    section = Section(f"{experiment.name}: fitness (Fig. 5)")
    try:
        curves = fitness_curves(session, experiment)
    except MorphevoError as exc:
        section.paragraphs.append(f"No fitness figure: {exc}.")
        return section
    path = folder / "fitness.png"
    plot_fitness([curves], path).clear()
    caption = (
        f"Fig. 5: per generation, the population's max and mean fitness (xy displacement, paper Eq. 4), "
        f"mean and std over {curves.maximum.shape[0]} repetitions."
    )
    section.figures.append(Figure(path, caption))
    return section


def _draw_bodies(chosen: Sequence[ChosenAgent], path: Path) -> tuple[Path | None, dict[int, int], list[str]]:
    """The chosen bodies drawn from above (Figs. 8-9); their hinge counts; those that cannot develop."""
    bodies, hinges, notes = [], {}, []
    for agent in chosen:
        try:
            body, _ = develop(genome_from_dict(agent.individual.genome))
        except Exception as exc:
            notes.append(
                f"Individual {agent.individual_id} cannot be drawn: its genome does not develop ({exc})."
            )
            continue
        bodies.append((agent, body))
        hinges[agent.individual_id] = len(body.hinges)
    if not bodies:
        return None, hinges, notes
    columns = min(len(bodies), BODIES_PER_ROW)
    rows = math.ceil(len(bodies) / columns)
    fig = MplFigure(figsize=(3.4 * columns + 1.8, 3.2 * rows), layout="constrained")
    axes = fig.subplots(rows, columns, squeeze=False).ravel()
    for k, (ax, (agent, body)) in enumerate(zip(axes, bodies, strict=False)):
        title = f"rank {agent.rank}: individual {agent.individual_id}"
        draw_body(body, ax, title, legend=k == len(bodies) - 1)
    for ax in axes[len(bodies) :]:
        ax.set_axis_off()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    fig.clear()
    return path, hinges, notes


def _chosen_section(experiment: Experiment, chosen: Sequence[ChosenAgent], folder: Path) -> Section:
    section = Section(f"{experiment.name}: chosen agents (Figs. 8-9)")
    if not chosen:
        section.paragraphs.append(
            f"No agents chosen yet: run `morphevo select --experiment {experiment.name}` (then steer)."
        )
        return section
    path, hinges, notes = _draw_bodies(chosen, folder / "chosen-bodies.png")
    names = list(chosen[0].measures)
    section.paragraphs.append(
        f"{len(chosen)} agents chosen from the final generation of every repetition, most diverse first, "
        f"by the measures {', '.join(names)} (paper-notes section 8)."
    )
    section.paragraphs += notes
    rows = [
        [
            agent.rank,
            agent.individual_id,
            agent.individual.repetition.index,
            agent.individual.fitness,
            hinges.get(agent.individual_id, "n/a"),
            "n/a" if agent.diversity is None else agent.diversity,
        ]
        for agent in chosen
    ]
    header = ["rank", "individual", "repetition", "fitness (m)", "hinges", "diversity"]
    section.tables.append(Table(header, rows, "The chosen agents, most diverse first."))
    measures = [[name, *(agent.measures[name] for agent in chosen)] for name in names]
    header = ["measure", *(f"individual {agent.individual_id}" for agent in chosen)]
    section.tables.append(Table(header, measures, "The measure vectors the choice used."))
    if path is not None:
        caption = "The chosen bodies from above (paper Figs. 8-9), hinges numbered in depth-first order."
        section.figures.append(Figure(path, caption))
    return section


def _setups(session: Session, individual_ids: Sequence[int]) -> dict[SteeringSetup, tuple[float, ...]]:
    """Every steering setup run on these individuals, with its gains (ascending)."""
    query = (
        select(
            SteeringRun.input_hinge,
            SteeringRun.physics,
            SteeringRun.duration,
            SteeringRun.dynamics,
            SteeringRun.gain,
        )
        .where(SteeringRun.individual_id.in_(individual_ids))
        .distinct()
    )
    setups: dict[SteeringSetup, set[float]] = {}
    for hinge, physics, duration, dynamics, gain in session.execute(query):
        setups.setdefault(SteeringSetup(hinge, physics, duration, dynamics), set()).add(gain + 0.0)
    order = sorted(setups, key=lambda s: (s.input_hinge, s.dynamics, s.physics, s.duration))
    return {setup: tuple(sorted(setups[setup])) for setup in order}


def _runs_table(
    session: Session, chosen: Sequence[ChosenAgent], setup: SteeringSetup, gains: Sequence[float]
) -> Table:
    """Fitness of every run (robot x gain); "failed" or "not run" where there is none."""
    ids = [agent.individual_id for agent in chosen]
    runs = stored_runs(session, ids, setup)

    def cell(robot: int, gain: float) -> object:
        run = runs.get((robot, gain))
        return "not run" if run is None else "failed" if run.failure else run.fitness

    rows = [[robot, *(cell(robot, gain) for gain in gains)] for robot in ids]
    header = ["individual", *(f"gain {gain:g}" for gain in gains)]
    return Table(header, rows, "Fitness (xy displacement, m) of each steering run.")


def _cascade_table(table: CascadeTable) -> Table:
    header, rows = cascade_rows(table)
    first = table.cells[next(iter(table.cells))]
    counts = [f"{first[m].n_robots} ({first[m].n_dropped})" for m in table.metrics]
    return Table(header, [*rows, ["robots used (dropped)", *counts]], cascade_caption(table))


def _verdicts_table(data: SteeringData) -> Table:
    criteria = ["lateral", "heading"] if data.has_heading else ["lateral"]
    steered = [gain for gain in data.gains if gain != 0]
    results = {criterion: steering_verdicts(data, criterion) for criterion in criteria}
    header = ["robot"]
    for criterion in criteria:
        unit = CRITERION_UNITS[criterion]
        header += [f"verdict ({criterion})", *(f"gain {g:g}: {criterion} ({unit})" for g in steered)]
    rows = []
    for k, robot in enumerate(data.robots):
        row: list[object] = [robot]
        for criterion in criteria:
            verdict = results[criterion][k]
            row += [str(verdict.verdict), *(verdict.deviations[g] for g in steered)]
        rows.append(row)
    caption = (
        "Deviation of each steered run from the zero-gain run, left positive: 'as intended' when every "
        "positive gain goes left and every negative gain right, 'swapped' the reverse."
    )
    return Table(header, rows, caption, digits=4)


def _analysis_sections(title: str, data: SteeringData, folder: Path, seed: int) -> list[Section]:
    """Figs. 6, 10-13, Table I and the verdicts of one trajectory folder."""
    table = correlation_cascade(data, "numeric", rng=np.random.default_rng(seed), n_bootstrap=N_BOOTSTRAP)
    paths = {name: folder / f"{name}.png" for name in ("sensory-input", "paths", "correlations", "cascade")}
    plot_sensory_input(data, paths["sensory-input"]).clear()
    plot_paths(data, paths["paths"]).clear()
    plot_robot_correlations(data, paths["correlations"], "numeric").clear()
    plot_cascade(table, paths["cascade"]).clear()
    metrics = ", ".join(METRIC_LABELS[m] for m in table.metrics)
    parts = [
        (
            "sensory input (Fig. 6)",
            "sensory-input",
            "Fig. 6: s (paper Eq. 3) over time per robot and gain; dashed: its mean, band: +- one std.",
        ),
        (
            "paths and theta (Figs. 10, 12)",
            "paths",
            "Figs. 10, 12: the core's path per gain (green negative, "
            "light blue none, dark blue positive) and theta = atan2(y, x) of its position (not the heading).",
        ),
        (
            "per-robot correlations (Figs. 11, 13)",
            "correlations",
            f"Figs. 11, 13: per robot, Pearson r of the "
            f"gain with {metrics} (numeric gains; angles as the change from the zero-gain run).",
        ),
    ]
    sections = [
        Section(f"{title}: {name}", figures=[Figure(paths[stem], caption)]) for name, stem, caption in parts
    ]
    cascade = Section(
        f"{title}: correlation cascade (Table I)",
        [
            f"Pearson r across robots of each measure with each per-robot correlation; {N_BOOTSTRAP} "
            f"bootstrap resamples of the robots (seed {seed})."
        ],
        [_cascade_table(table)],
        [Figure(paths["cascade"], "Table I as a heat map.")],
    )
    return [*sections, cascade, Section(f"{title}: verdicts", tables=[_verdicts_table(data)])]


def _steering_sections(
    session: Session, experiment: Experiment, chosen: Sequence[ChosenAgent], folder: Path, seed: int
) -> list[Section]:
    setups = _setups(session, [agent.individual_id for agent in chosen])
    if not setups:
        return [
            Section(
                f"{experiment.name}: steering",
                [f"Steering has not run yet: run `morphevo steer --experiment {experiment.name}`."],
            )
        ]
    sections = []
    for setup, gains in setups.items():
        title = f"{experiment.name}: steering ({setup.describe()})"
        name = f"hinge{setup.input_hinge}-{setup.dynamics}-{setup.physics}-{setup.duration:g}s"
        where = folder / f"steering-{name}"
        trajectories = where / "trajectories"
        for stale in trajectories.glob(f"*{FILE_SUFFIX}"):
            stale.unlink()
        export = export_runs(session, experiment.id, setup, gains, trajectories)
        intro = Section(
            title,
            [
                f"Gains {', '.join(f'{g:g}' for g in gains)}; {len(export.robots)} of {len(chosen)} chosen "
                f"agents have a successful run for every gain (trajectory folder: {trajectories.name}/).",
                *export.notes,
            ],
            [_runs_table(session, chosen, setup, gains)],
        )
        sections.append(intro)
        try:
            data = read_steering_folder(trajectories)
        except MorphevoError as exc:
            intro.paragraphs.append(f"No analysis of these runs: {exc}")
            continue
        sections += _analysis_sections(title, data, where, seed)
    return sections


def _check_out(out_dir: Path) -> None:
    if out_dir.exists() and not out_dir.is_dir():
        raise MorphevoError(f"{out_dir} exists and is not a folder")


def write_report(
    store: Store,
    out_dir: str | Path,
    experiments: Sequence[int | str] | None = None,
    *,
    seed: int = 0,
    progress: bool = False,
) -> Path:
    """Write ``out_dir/report.html`` for the experiments named (ids or names; None: all) and return it.

    ``seed`` seeds Table I's bootstrap (one fresh generator per table). Unknown experiments raise
    ``MorphevoError`` before anything is written.
    """
    out = Path(out_dir)
    _check_out(out)
    with store.session() as session:
        wanted = [find_experiment(session, e) for e in experiments or []] or all_experiments(session)
        if not wanted:
            raise MorphevoError(f"{store.url} holds no experiment")
        sections: list[Section] = []
        for experiment in tqdm(wanted, unit="experiment", desc="report", disable=not progress):
            folder = out / experiment.name
            chosen = chosen_agents(session, experiment.id)
            sections += [
                _settings_section(experiment),
                _fitness_section(session, experiment, folder),
                _chosen_section(experiment, chosen, folder),
            ]
            if chosen:
                sections += _steering_sections(session, experiment, chosen, folder, seed)
    meta = {
        "store": store.url,
        "experiments": ", ".join(e.name for e in wanted),
        "morphevo": __version__,
        "bootstrap seed": str(seed),
    }
    return write_page(out / "report.html", "morphevo steering study", sections, meta)
