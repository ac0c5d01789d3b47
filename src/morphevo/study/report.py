"""The study's report: one self-contained HTML page of the whole study, from the store alone.

First a summary (``study.report_summary``): what ran, how long, the verdict counts per experiment and
the headline correlations, every verdict word defined. Then per experiment: its settings with units,
Fig. 5 (fitness), the chosen agents (Figs. 8-9, bodies drawn to one scale), then per steering setup
(input hinge, physics, duration) the runs and their analysis (``study.report_steering``: Figs. 6, 10-13,
Table I, verdicts). The steering runs go through the analysis of the published data: they are exported
as a trajectory folder (kept in the output folder) and read back with ``read_steering_folder``. A part
whose data are not there yet (no choice, no steering runs, gains without 0 or without both signs) says
so. The PNGs stay next to the page, in one folder per experiment.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from sqlalchemy import func, select
from sqlalchemy.orm import Session
from tqdm import tqdm

from morphevo import __version__
from morphevo.body.draw import DPI as BODY_DPI
from morphevo.body.draw import draw_bodies
from morphevo.errors import MorphevoError
from morphevo.evolve.fitness_plot import fitness_curves, plot_fitness
from morphevo.genome.genome import develop
from morphevo.genome.serialize import genome_from_dict
from morphevo.store.db import Store, find_experiment, population_fitness
from morphevo.store.db import experiments as all_experiments
from morphevo.store.schema import ChosenAgent, Experiment, Generation, Repetition, RunLog, SteeringRun
from morphevo.study.choose import chosen_agents
from morphevo.study.html import Figure, Section, Table, write_page
from morphevo.study.report_steering import SetupDigest, analyse_setup
from morphevo.study.report_summary import ExperimentDigest, summary_sections
from morphevo.study.report_terms import describe_physics, describe_setup, setting_rows
from morphevo.study.steer import SteeringSetup, export_runs, stored_runs
from morphevo.study.trajectories import FILE_SUFFIX, read_steering_folder


def _settings_section(experiment: Experiment) -> Section:
    rows = setting_rows(experiment.settings)
    rows += [["seed", str(experiment.seed)], ["code version", experiment.code_version]]
    physics = describe_physics(experiment.settings.get("physics", "paper"))
    return Section(
        f"Experiment {experiment.name}",
        [f"Experiment id {experiment.id}, evolved in physics {physics}."],
        [
            Table(
                ["setting", "value"], rows, "The experiment's settings as the store records them, with units."
            )
        ],
    )


def _evaluation_seconds(session: Session, experiment: Experiment) -> float:
    """Wall-clock seconds spent evaluating: per generation index, the batch's time (the longest
    repetition's record: one batch evaluates a generation of every repetition), summed."""
    per_generation = (
        select(func.max(RunLog.seconds).label("seconds"))
        .join(Generation, Generation.id == RunLog.generation_id)
        .join(Repetition, Repetition.id == Generation.repetition_id)
        .where(Repetition.experiment_id == experiment.id)
        .group_by(Generation.index)
        .subquery()
    )
    return float(session.scalar(select(func.coalesce(func.sum(per_generation.c.seconds), 0.0))))


def _best_final_fitness(session: Session, experiment: Experiment) -> float:
    last: dict[int, tuple[int, float]] = {}
    for repetition, generation, best, _ in population_fitness(session, experiment.id):
        if repetition not in last or generation > last[repetition][0]:
            last[repetition] = (generation, best)
    return max((best for _, best in last.values()), default=float("nan"))


def _fitness_section(session: Session, experiment: Experiment, folder: Path) -> Section:
    section = Section("Fig. 5: fitness", level=3)
    try:
        curves = fitness_curves(session, experiment)
    except MorphevoError as exc:
        section.paragraphs.append(f"No fitness figure: {exc}.")
        return section
    path = folder / "fitness.png"
    plot_fitness([curves], path).clear()
    caption = (
        "Fig. 5: per generation, the population's max and mean fitness, the xy displacement "
        f"(m) from start to end of an evaluation (paper Eq. 4); lines: mean over the "
        f"{curves.maximum.shape[0]} repetitions, bands: ± one standard deviation."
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
        bodies.append(
            (body, f"rank {agent.rank}: individual {agent.individual_id}, {len(body.hinges)} hinges")
        )
        hinges[agent.individual_id] = len(body.hinges)
    if not bodies:
        return None, hinges, notes
    figure = draw_bodies(bodies)
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=BODY_DPI)
    figure.clear()
    return path, hinges, notes


def _chosen_section(experiment: Experiment, chosen: Sequence[ChosenAgent], folder: Path) -> Section:
    section = Section("Figs. 8-9: chosen agents", level=3)
    if not chosen:
        section.paragraphs.append(
            f"No agents chosen yet: run `morphevo select --experiment {experiment.name}` (then steer)."
        )
        return section
    path, hinges, notes = _draw_bodies(chosen, folder / "chosen-bodies.png")
    names = list(chosen[0].measures)
    section.paragraphs.append(
        f"{len(chosen)} agents chosen from the final generation of every repetition, most diverse first "
        f"(diversity: mean Euclidean distance of an agent's measure vector to the other candidates'), by "
        f"the measures {', '.join(names)} (docs/steering-study.md, select)."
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
    section.tables.append(Table(header, rows, "The chosen agents, most diverse first; fitness as evolved."))
    measures = [[name, *(agent.measures[name] for agent in chosen)] for name in names]
    header = ["measure", *(f"individual {agent.individual_id}" for agent in chosen)]
    section.tables.append(Table(header, measures, "The measure vectors the choice used (docs/measures.md)."))
    if path is not None:
        caption = (
            "Figs. 8-9: the chosen bodies seen from above (x, y in m; the core's front is +x), modules by "
            "kind (legend above), each hinge numbered in depth-first order (the oscillator its number names; "
            "hinge 0 receives the sensory input). A black bar is a horizontal hinge axis (the limb lifts), a "
            "circled dot a vertical one (it swings in the plane). All are drawn to one scale, so sizes "
            "compare directly (a body too large for it is drawn smaller and says so in its title); ticks "
            "in m, grid lines every 0.1 m."
        )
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
    header = ["individual", *(f"gain {gain:g}: fitness (m)" for gain in gains)]
    caption = (
        f"Each steering run's fitness: xy displacement (m) from start to end in {setup.duration:g} s "
        "(paper Eq. 4); failed: the simulation failed (reason in the notes); not run: nothing stored."
    )
    return Table(header, rows, caption)


def _steering_sections(
    session: Session,
    experiment: Experiment,
    chosen: Sequence[ChosenAgent],
    out: Path,
    seed: int,
    digest: ExperimentDigest,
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
        listed = ", ".join(f"{g:g}" for g in gains)
        setup_digest = SetupDigest(describe_setup(setup), gains, len(chosen))
        digest.setups.append(setup_digest)
        name = f"hinge{setup.input_hinge}-{setup.dynamics}-{setup.physics}-{setup.duration:g}s"
        where = out / experiment.name / f"steering-{name}"
        trajectories = where / "trajectories"
        for stale in trajectories.glob(f"*{FILE_SUFFIX}"):
            stale.unlink()
        export = export_runs(session, experiment.id, setup, gains, trajectories)
        intro = Section(
            f"{experiment.name}: steering, {describe_setup(setup)}",
            [
                f"Every chosen agent re-simulated for {setup.duration:g} s in physics "
                f"{describe_physics(setup.physics)} with each sensory gain ({listed}), s of Eq. 3 entering "
                f"the oscillator of hinge {setup.input_hinge}. {len(export.robots)} of "
                f"{len(chosen)} chosen agents have a successful run for every gain; their trajectories are "
                f"in {trajectories.relative_to(out).as_posix()}/ (the published data's layout).",
                *export.notes,
            ],
            [_runs_table(session, chosen, setup, gains)],
        )
        sections.append(intro)
        try:
            data = read_steering_folder(trajectories)
        except MorphevoError as exc:
            intro.paragraphs.append(f"No analysis of these runs: {exc}")
            setup_digest.missing = f"no analysis: {exc}"
            continue
        sections += analyse_setup(data, where, seed, setup_digest)
    return sections


def _experiment_sections(
    session: Session, experiment: Experiment, out: Path, seed: int
) -> tuple[list[Section], ExperimentDigest]:
    chosen = chosen_agents(session, experiment.id)
    digest = ExperimentDigest(
        experiment.name,
        experiment.settings,
        _evaluation_seconds(session, experiment),
        _best_final_fitness(session, experiment),
        len(chosen),
    )
    folder = out / experiment.name
    sections = [
        _settings_section(experiment),
        _fitness_section(session, experiment, folder),
        _chosen_section(experiment, chosen, folder),
    ]
    if chosen:
        sections += _steering_sections(session, experiment, chosen, out, seed, digest)
    return sections, digest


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
    job: Mapping[str, Any] | None = None,
    elapsed_s: float | None = None,
) -> Path:
    """Write ``out_dir/report.html`` for the experiments named (ids or names; None: all) and return it.

    ``seed`` seeds Table I's bootstrap (one fresh generator per table). ``job`` (a job record, as in
    job.json) and ``elapsed_s`` (its wall time so far) add what the job ran and how long it took to the
    summary. Unknown experiments raise ``MorphevoError`` before anything is written.
    """
    out = Path(out_dir)
    _check_out(out)
    with store.session() as session:
        wanted = [find_experiment(session, e) for e in experiments or []] or all_experiments(session)
        if not wanted:
            raise MorphevoError(f"{store.url} holds no experiment")
        body: list[Section] = []
        digests = []
        for experiment in tqdm(wanted, unit="experiment", desc="report", disable=not progress):
            sections, digest = _experiment_sections(session, experiment, out, seed)
            body += sections
            digests.append(digest)
    meta = {
        "store": store.url,
        "experiments": ", ".join(e.name for e in wanted),
        "morphevo": __version__,
        "bootstrap seed": str(seed),
    }
    title = "morphevo steering study" + (f": job {job.get('name')!r}" if job else "")
    sections = [*summary_sections(digests, store.url, job, elapsed_s), *body]
    return write_page(out / "report.html", title, sections, meta)
