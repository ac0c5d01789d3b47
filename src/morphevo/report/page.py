"""The study's report: one self-contained HTML page of the whole study, from the store alone.

First the summary (``report.summary``): a figure of every chosen agent's paths with its verdict (and
its calibrated verdict and goto directions where stored), then the counts: verdicts, calibration, goto,
headline correlations. Then per experiment: Fig. 5 (fitness), the chosen agents (Figs. 8-9, bodies
drawn to one scale), per steering setup (input hinge, physics, duration) the runs and their analysis
(``report.steering``: Figs. 6, 10-13, Table I, verdicts; ``report.replicates``), its calibrations
(``report.calibration``) and goto evaluations (``report.goto``). Then the settings (what ran, the
job's, each experiment's) and last the glossary: every word the page links to, defined once
(``report.terms``). The steering runs go through the analysis of the published data: they are exported
as a trajectory folder (kept in the output folder) and read back with ``read_steering_folder``. A part
whose data are not there yet (no choice, no steering runs, gains without 0 or without both signs) says
so. The PNGs stay next to the page, in one folder per experiment.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from sqlalchemy import func, select
from sqlalchemy.orm import Session
from tqdm import tqdm

from morphevo import __version__
from morphevo.analysis.commands import CommandVerdict
from morphevo.analysis.significance import SteeringVerdict
from morphevo.analysis.trajectories import FILE_SUFFIX, SteeringData, read_steering_folder
from morphevo.body.draw import DPI as BODY_DPI
from morphevo.body.draw import draw_bodies
from morphevo.errors import MorphevoError
from morphevo.evolve.fitness_plot import fitness_curves, plot_fitness
from morphevo.report.calibration import calibration_sections
from morphevo.report.glance import ExperimentGlance, agents_of
from morphevo.report.goto import evaluations, goto_sections
from morphevo.report.html import Figure, Section, Table, slug, term, write_page
from morphevo.report.replicates import dose_section, significance_section, verdict_counts
from morphevo.report.steering import SetupDigest, analyse_setup
from morphevo.report.summary import ExperimentDigest, settings_sections, summary_sections
from morphevo.report.terms import GLOSSARY, describe_setup, physics, physics_definitions, setting_rows
from morphevo.steering.choose import chosen_agents
from morphevo.steering.steer import (
    EVOLVED_CHANNEL,
    Export,
    SteeringSetup,
    default_input,
    describe_input,
    experiment_settings,
    export_runs,
    stored_runs,
)
from morphevo.store.db import Store, final_members, find_experiment, population_fitness
from morphevo.store.db import experiments as all_experiments
from morphevo.store.schema import ChosenAgent, Experiment, Generation, Repetition, RunLog, SteeringRun


def _settings_title(experiment: Experiment) -> str:
    return f"Settings of {experiment.name}"


def _settings_section(experiment: Experiment) -> Section:
    rows = setting_rows(experiment.settings)
    rows += [["seed", str(experiment.seed)], ["code version", experiment.code_version]]
    caption = f"The settings of {experiment.name} as the store records them, with units."
    return Section(_settings_title(experiment), tables=[Table(["setting", "value"], rows, caption)], level=3)


def _experiment_intro(experiment: Experiment) -> Section:
    where = f"[{_settings_title(experiment)}](#{slug(_settings_title(experiment))})"
    evolved = physics(experiment.settings.get("physics", "paper"))
    return Section(
        f"Experiment {experiment.name}",
        [f"Experiment id {experiment.id}, evolved in physics {evolved}; its settings: {where}."],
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
    caption = f"Fig. 5 of {experiment.name}: the mean over its {curves.maximum.shape[0]} repetitions."
    reading = (
        f"Per generation, the population's max and mean {term('fitness', 'fitness')}; lines: the mean over "
        "the repetitions, bands: ± one standard deviation."
    )
    section.figures.append(Figure(path, caption, kind="Fig. 5", reading=reading))
    return section


def _draw_bodies(
    experiment: Experiment, chosen: Sequence[ChosenAgent], path: Path
) -> tuple[Path | None, dict[int, int], list[str]]:
    """The chosen bodies drawn from above (Figs. 8-9), each with its evolved sensory channel where it has
    one; their hinge counts; those that cannot develop."""
    settings = experiment_settings(experiment)
    bodies, channels, hinges, notes = [], [], {}, []
    for agent in chosen:
        try:
            body, brain = settings.develop(agent.individual.genome)
        except Exception as exc:
            notes.append(
                f"Individual {agent.individual_id} cannot be drawn: its genome does not develop ({exc})."
            )
            continue
        bodies.append(
            (body, f"rank {agent.rank}: individual {agent.individual_id}, {len(body.hinges)} hinges")
        )
        channels.append(brain.input_weights)
        hinges[agent.individual_id] = len(body.hinges)
    if not bodies:
        return None, hinges, notes
    figure = draw_bodies(bodies, channels=channels)
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=BODY_DPI)
    figure.clear()
    return path, hinges, notes


def _chosen_section(
    session: Session, experiment: Experiment, chosen: Sequence[ChosenAgent], folder: Path
) -> Section:
    section = Section("Figs. 8-9: chosen agents", level=3)
    if not chosen:
        section.paragraphs.append(
            f"No agents chosen yet: run `morphevo select --experiment {experiment.name}` (then steer)."
        )
        return section
    path, hinges, notes = _draw_bodies(experiment, chosen, folder / "chosen-bodies.png")
    names = list(chosen[0].measures)
    section.paragraphs.append(
        f"{len(chosen)} agent(s) chosen by their {term('diversity', 'diversity')}, most diverse first."
    )
    section.paragraphs += notes
    selected = {m.individual_id: m.fitness for m in final_members(session, experiment.id)}
    rows = [
        [
            agent.rank,
            agent.individual_id,
            agent.individual.repetition.index,
            selected.get(agent.individual_id, agent.individual.fitness),
            hinges.get(agent.individual_id, "n/a"),
            "n/a" if agent.diversity is None else agent.diversity,
        ]
        for agent in chosen
    ]
    header = ["rank", "individual", "repetition", f"{term('fitness', 'fitness')} (m)", "hinges", "diversity"]
    caption = (
        f"The chosen agents of {experiment.name}, most diverse first; fitness as selection used it in the "
        "final population (with re-scored survivors, the mean of their scores; docs/evolution.md)."
    )
    section.tables.append(Table(header, rows, caption))
    measures = [[name, *(agent.measures[name] for agent in chosen)] for name in names]
    header = ["measure", *(f"individual {agent.individual_id}" for agent in chosen)]
    caption = f"The measure vectors the choice of {experiment.name} used (docs/measures.md)."
    section.tables.append(Table(header, measures, caption))
    if path is not None:
        reading = (
            "Seen from above (x, y in m; the core's front is +x), modules by kind (legend above), each hinge "
            "numbered in depth-first order (the oscillator its number names; hinge 0 receives the sensory "
            "input). A black bar is a horizontal hinge axis (the limb lifts), a circled dot a vertical one "
            "(it swings in the plane). All are drawn to one scale, so sizes compare directly (a body too "
            "large for it is drawn smaller and says so in its title); ticks in m, grid lines every 0.1 m."
        )
        caption = f"Figs. 8-9: the chosen bodies of {experiment.name}."
        section.figures.append(Figure(path, caption, kind="Figs. 8-9", reading=reading))
    return section


#: Per gain, the replicates 0..k-1 every robot of a setup has (k).
Counts = dict[float, int]


def _setups(session: Session, individual_ids: Sequence[int]) -> dict[SteeringSetup, Counts]:
    """Every steering setup run on these individuals, with, per gain (ascending), the replicates
    0..k-1 stored (successful or failed) for every individual with runs in the setup."""
    query = select(
        SteeringRun.input_hinge,
        SteeringRun.physics,
        SteeringRun.duration,
        SteeringRun.dynamics,
        SteeringRun.individual_id,
        SteeringRun.gain,
        SteeringRun.replicate,
    ).where(SteeringRun.individual_id.in_(individual_ids))
    stored: dict[SteeringSetup, dict[float, dict[int, set[int]]]] = {}
    for hinge, physics_name, duration, dynamics, individual, gain, replicate in session.execute(query):
        setup = SteeringSetup(hinge, physics_name, duration, dynamics)
        stored.setdefault(setup, {}).setdefault(gain + 0.0, {}).setdefault(individual, set()).add(replicate)
    order = sorted(stored, key=lambda s: (s.input_hinge, s.dynamics, s.physics, s.duration))
    setups = {}
    for setup in order:
        robots = {individual for by_robot in stored[setup].values() for individual in by_robot}
        setups[setup] = {
            gain: min(_leading(stored[setup][gain].get(robot, set())) for robot in robots)
            for gain in sorted(stored[setup])
        }
    return setups


def _leading(replicates: set[int]) -> int:
    """k such that 0..k-1 are all in ``replicates`` and k is not."""
    k = 0
    while k in replicates:
        k += 1
    return k


def _bounded(gains: Sequence[float]) -> bool:
    """The gains hold 0, a negative and a positive gain (what the analysis needs)."""
    return 0.0 in gains and min(gains) < 0 < max(gains)


def analysed_runs(
    setup: SteeringSetup, counts: Counts, job: Mapping[str, Any] | None, own_input: int = 0
) -> tuple[tuple[float, ...], int]:
    """The gains and replicates a setup's analysis uses: the job's steering where the setup is the
    job's (its input hinge, ``own_input`` the experiment's own where the job names none, physics and
    duration), else the complete replicates that give the most runs (ties: more replicates) over gains
    holding 0 and both signs."""
    steering = (job or {}).get("steering") or {}
    wanted = steering.get("input_hinge")
    if (
        steering
        and setup.input_hinge == (own_input if wanted is None else wanted)
        and setup.physics == (job or {}).get("physics")
        and setup.duration == steering.get("duration")
    ):
        return tuple(sorted(steering["gains"])), int(steering.get("replicates", 1))
    best: tuple[int, int, tuple[float, ...]] | None = None
    for k in sorted({n for n in counts.values() if n >= 1}):
        gains = tuple(g for g, n in counts.items() if n >= k)
        if _bounded(gains) and (best is None or len(gains) * k >= best[0]):
            best = (len(gains) * k, k, gains)
    return (best[2], best[1]) if best else (tuple(counts), 1)


def dose_runs(counts: Counts) -> tuple[tuple[float, ...], int] | None:
    """Every gain with replicates (2 or more) and the replicates all of them have, if they can be
    analysed."""
    gains = tuple(g for g, n in counts.items() if n >= 2)
    return (gains, min(counts[g] for g in gains)) if gains and _bounded(gains) else None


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
        f"Each steering run's {term('fitness', 'fitness')} (m) in {setup.duration:g} s, per agent and gain."
    )
    reading = "Failed: the simulation failed (the reason is in the notes); not run: nothing stored."
    return Table(header, rows, caption, kind="the steering runs", reading=reading)


def _export(
    session: Session,
    experiment: Experiment,
    setup: SteeringSetup,
    gains: Sequence[float],
    replicates: int,
    folder: Path,
) -> Export:
    """The setup's runs of ``gains`` x ``replicates`` exported to ``folder`` (emptied of earlier ones)."""
    for stale in folder.glob(f"*{FILE_SUFFIX}"):
        stale.unlink()
    return export_runs(session, experiment.id, setup, gains, folder, replicates)


def _calibration_only(setups: Mapping[SteeringSetup, Counts]) -> list[SteeringSetup]:
    """Setups at an input hinge other than 0 without zero-gain runs, beside a hinge-0 setup with them:
    a calibration's candidates, whose zero-gain runs are stored once, under hinge 0."""
    return [
        setup
        for setup, counts in setups.items()
        if setup.input_hinge != 0
        and 0.0 not in counts
        and 0.0 in setups.get(dataclasses.replace(setup, input_hinge=0), {})
    ]


def _steering_sections(
    session: Session,
    experiment: Experiment,
    chosen: Sequence[ChosenAgent],
    out: Path,
    seed: int,
    digest: ExperimentDigest,
    job: Mapping[str, Any] | None,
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
    candidates = _calibration_only(setups)
    for setup, counts in setups.items():
        if setup in candidates:
            continue
        gains, replicates = analysed_runs(setup, counts, job, default_input(experiment))
        listed = ", ".join(f"{g:g}" for g in gains)
        setup_digest = SetupDigest(describe_setup(setup), gains, len(chosen), replicates=replicates)
        digest.setups.append(setup_digest)
        entry = "channel" if setup.input_hinge == EVOLVED_CHANNEL else f"hinge{setup.input_hinge}"
        name = f"{entry}-{setup.dynamics}-{setup.physics}-{setup.duration:g}s"
        where = out / experiment.name / f"steering-{name}"
        trajectories = where / "trajectories"
        export = _export(session, experiment, setup, gains, replicates, trajectories)
        each = (
            f", {replicates} {term('replicate', 'replicates')} (0-{replicates - 1})" if replicates > 1 else ""
        )
        others = [f"{g:g} ({n})" for g, n in counts.items() if g not in gains or n > replicates]
        intro = Section(
            f"{experiment.name}: steering, {describe_setup(setup)}",
            [
                f"Gains {listed}{each}, {term('sensory-input', 's')} entering "
                f"{describe_input(setup.input_hinge).removeprefix('input ')}.",
                f"{len(export.robots)} of {len(chosen)} chosen agents have a successful run for every gain"
                f"{' and replicate' if replicates > 1 else ''}; their trajectories are in "
                f"{trajectories.relative_to(out).as_posix()}/ (the published data's layout).",
                *export.notes,
            ],
            [_runs_table(session, chosen, setup, gains)],
        )
        if others:
            intro.paragraphs.append(
                f"{experiment.name} has more runs of this setup (gain, with the replicates every agent has): "
                f"{', '.join(others)}; the dose-response below uses them all."
            )
        sections.append(intro)
        try:
            data = read_steering_folder(trajectories)
        except MorphevoError as exc:
            intro.paragraphs.append(f"No analysis of these runs: {exc}")
            setup_digest.missing = f"no analysis: {exc}"
            continue
        sections += analyse_setup(data, where, seed, setup_digest, experiment.name)
        sections += _replicate_sections(session, experiment, setup, counts, data, where, setup_digest)
        if digest.glance is None:
            shown = setup_digest.statistical or setup_digest.single
            digest.glance = ExperimentGlance(experiment.name, data.gains, agents_of(data, shown))
    if candidates:
        hinges = ", ".join(str(s.input_hinge) for s in candidates)
        sections.append(
            Section(
                f"{experiment.name}: runs at other input hinges",
                [f"Hinge(s) {hinges}: {term('calibration', 'calibration')} candidates, judged below."],
            )
        )
    return sections


def _replicate_sections(
    session: Session,
    experiment: Experiment,
    setup: SteeringSetup,
    counts: Counts,
    data: SteeringData,
    where: Path,
    digest: SetupDigest,
) -> list[Section]:
    """With replicates: the statistical verdict of ``data`` and the dose-response over every gain with
    replicates (with one run per gain: nothing)."""
    sections = []
    if data.replicates > 1:
        section, digest.statistical, turns = significance_section(data, experiment.name)
        if digest.statistical:
            digest.significance = verdict_counts(digest.statistical, [str(w) for w in SteeringVerdict])
            digest.commands = verdict_counts(turns, [str(w) for w in CommandVerdict])
        sections.append(section)
    dose = dose_runs(counts)
    if dose is None:
        return sections
    gains, replicates = dose
    if (gains, replicates) == (data.gains, data.replicates):
        dose_data, note = data, ""
    else:
        folder = where / "dose-trajectories"
        export = _export(session, experiment, setup, gains, replicates, folder)
        try:
            dose_data = read_steering_folder(folder)
        except MorphevoError as exc:
            return [*sections, Section("dose-response", [f"No dose-response: {exc}"], level=3)]
        note = (
            f"For {experiment.name}: every gain stored for this setup, with the replicates all agents have "
            f"(exported to {folder.name}/ beside the trajectories). {' '.join(export.notes)}"
        )
    sections.append(dose_section(dose_data, where / "dose-response.png", note, experiment.name))
    return sections


def _experiment_sections(
    store: Store,
    session: Session,
    experiment: Experiment,
    out: Path,
    seed: int,
    job: Mapping[str, Any] | None,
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
        _experiment_intro(experiment),
        _fitness_section(session, experiment, folder),
        _chosen_section(session, experiment, chosen, folder),
    ]
    if chosen:
        sections += _steering_sections(session, experiment, chosen, out, seed, digest, job)
        calibration, digest.calibrations = calibration_sections(store, experiment, chosen, job)
        sections += calibration
    goto, digest.goto = goto_sections(session, experiment.id, experiment.name, folder)
    sections += goto
    _annotate(digest)
    return sections, digest


def _annotate(digest: ExperimentDigest) -> None:
    """The summary figure's agents with their calibrated verdict (the first calibration's) and the
    directions reached in the latest goto evaluation, where stored."""
    if digest.glance is None:
        return
    calibrated = digest.calibrations[0].by_robot if digest.calibrations else {}
    reached = digest.goto[-1].reached() if digest.goto else {}
    for agent in digest.glance.agents:
        agent.calibrated = calibrated.get(agent.robot)
        agent.goto = reached.get(agent.robot)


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
            sections, digest = _experiment_sections(store, session, experiment, out, seed, job)
            body += sections
            digests.append(digest)
        settings = [_settings_section(experiment) for experiment in wanted]
        definitions = [*GLOSSARY, *physics_definitions(_physics_names(session, wanted, job))]
    meta = {
        "store": store.url,
        "experiments": ", ".join(e.name for e in wanted),
        "morphevo": __version__,
        "bootstrap seed": str(seed),
    }
    title = "morphevo steering study" + (f": job {job.get('name')!r}" if job else "")
    sections = [
        *summary_sections(digests, store.url, out, job, elapsed_s),
        *body,
        *settings_sections(digests, job),
        *settings,
    ]
    return write_page(out / "report.html", title, sections, meta, definitions)


def _physics_names(
    session: Session, experiments: Sequence[Experiment], job: Mapping[str, Any] | None
) -> list[str]:
    """Every physics the page can name: the experiments', the job's, the stored runs' and goto designs'."""
    names = [e.settings.get("physics", "paper") for e in experiments]
    names += [job["physics"]] if job and job.get("physics") else []
    names += session.scalars(select(SteeringRun.physics).distinct()).all()
    for experiment in experiments:
        names += [json.loads(e.design)["physics"] for e in evaluations(session, experiment.id)]
    return names
