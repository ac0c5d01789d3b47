"""Run a job: evolve every experiment, choose its agents, steer them, calibrate them, send them to
targets (goto), write the report.

Every stage is idempotent, so re-running an interrupted job continues it: evolution resumes from the
last committed generation of each repetition, a choice already recorded is kept (the folder's job
record guarantees it was made with these settings), stored steering and calibration runs and stored
calibration choices are skipped, and the trajectory folders and the report are written again. The
stages run in a fixed order (all evolution, then every choice, then every steering run, then every
calibration, then every goto evaluation), so an interrupted and resumed job stores the very rows, ids
included, of one never stopped.
"""

from __future__ import annotations

import contextlib
import time
from collections import Counter
from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from morphevo.analysis.commands import CommandVerdict, command_verdicts
from morphevo.analysis.significance import SteeringVerdict, steering_significance
from morphevo.analysis.trajectories import read_steering_folder
from morphevo.analysis.verdicts import Verdict, steering_verdicts
from morphevo.errors import MorphevoError
from morphevo.evolve.evaluation import default_workers
from morphevo.evolve.run import run_experiment
from morphevo.goto.evaluate import GotoSummary, run_goto_eval
from morphevo.job.estimate import estimate_job
from morphevo.job.folder import JobFolder, check_folder, prepare_folder
from morphevo.job.settings import JobExperiment, JobSettings
from morphevo.report.calibration import held_out_counts
from morphevo.report.page import write_report
from morphevo.steering.calibrate import CalibrationResult, run_calibration
from morphevo.steering.choose import choose_agents, chosen_agents
from morphevo.steering.steer import Export, SteeringSummary, run_steering
from morphevo.store.db import Store, find_experiment, open_store, population_fitness
from morphevo.store.lock import writing

#: Where the stage messages go (a no-op, or a printer to stderr).
Say = Callable[[str], None]
#: Spawn key of the estimate's random genomes, apart from the experiments' seeds (keys 0, 1, ...).
ESTIMATE_STREAM = 2**31


@dataclass(frozen=True)
class CalibrationOutcome:
    """An experiment's calibration on its held-out replicates: agents judged, how many of their choices
    qualified, and the verdict counts under the paper's protocol and the calibrated choice."""

    agents: int
    qualified: int
    paper: dict[str, int]
    calibrated: dict[str, int]

    @classmethod
    def of(cls, result: CalibrationResult) -> CalibrationOutcome:
        agents = result.agents
        qualified = sum(a.choice.qualified for a in agents)
        return cls(
            len(agents), qualified, held_out_counts(agents, "paper"), held_out_counts(agents, "calibrated")
        )

    def describe(self) -> str:
        """``as intended on held-out replicates: paper protocol 1 of 4, calibrated 2 of 4 (3 qualified)``."""
        word = str(SteeringVerdict.AS_INTENDED)
        return (
            f"{word} on held-out replicates: paper protocol {self.paper[word]} of {self.agents}, calibrated "
            f"{self.calibrated[word]} of {self.agents} ({self.qualified} choices qualified)"
        )


@dataclass(frozen=True)
class GotoOutcome:
    """An experiment's goto evaluation (docs/goto.md): per agent evaluated its directions reached of 8
    by feedback and by the open loop, and the share reaching at least 6."""

    successes: dict[int, int]
    baseline: dict[int, int]
    share_6_of_8: float | None

    @classmethod
    def of(cls, summary: GotoSummary) -> GotoOutcome:
        data = summary.as_dict()
        agents = data["agents"]
        return cls(
            {a["robot"]: a["successes"] for a in agents},
            {a["robot"]: a["baseline_successes"] for a in agents},
            data["share_6_of_8"],
        )

    def describe(self) -> str:
        """``directions reached of 8 by feedback: 7, 5, 6 (open loop 2, 1, 3); share with >= 6: 0.67``."""
        if not self.successes:
            return "no agent evaluated"
        share = "-" if self.share_6_of_8 is None else f"{self.share_6_of_8:.2f}"
        return (
            f"directions reached of 8 by feedback: {', '.join(map(str, self.successes.values()))} (open loop "
            f"{', '.join(map(str, self.baseline.values()))}); share with >= 6: {share}"
        )


@dataclass(frozen=True)
class ExperimentOutcome:
    """What one experiment of the job gave: the best fitness of its final populations (paper Eq. 4),
    its chosen agents (individual ids, by rank), the verdict counts of the robots steered with every
    gain in every replicate (``verdict_kind``: the statistical verdict with replicates, else the
    single-run verdict of criterion ``lateral``), with replicates their command verdict counts
    (``analysis.commands``; empty without), its calibration (None: none), its goto evaluation
    (None: none), where its trajectories and figures are, and notes."""

    name: str
    best_fitness: float
    chosen: list[int]
    verdicts: dict[str, int]
    verdict_kind: str
    commands: dict[str, int]
    calibration: CalibrationOutcome | None
    goto: GotoOutcome | None
    trajectories: Path
    figures: Path
    notes: list[str]


@dataclass(frozen=True)
class JobOutcome:
    """The finished job: its folder (database, report) and every experiment's outcome."""

    job: JobSettings
    folder: JobFolder
    experiments: list[ExperimentOutcome]
    seconds: float


def _last_generations(store: Store, name: str) -> dict[int, tuple[int, float]]:
    """Repetition index -> (last committed generation, its population's max fitness)."""
    with store.session() as session:
        try:
            experiment = find_experiment(session, name)
        except MorphevoError:
            return {}
        rows = population_fitness(session, experiment.id)
    return {r: (g, best) for r, g, best, _ in rows}


def remaining_evaluations(store: Store, experiment: JobExperiment) -> int:
    """Evaluations the experiment still has to run (all of them before it starts)."""
    settings = experiment.settings
    last = _last_generations(store, settings.name)
    total = settings.evaluations_until(settings.generations)
    return sum(
        total - (settings.evaluations_until(last[r][0]) if r in last else 0)
        for r in range(settings.repetitions)
    )


def _evolve(
    job: JobSettings,
    store: Store,
    db: str,
    workers: int | None,
    executor: Executor | None,
    say: Say,
    progress: bool,
) -> None:
    remaining = {e.settings.name: remaining_evaluations(store, e) for e in job.experiments}
    if job.timing_sample and any(remaining.values()):
        rng = np.random.default_rng(np.random.SeedSequence(job.seed, spawn_key=(ESTIMATE_STREAM,)))
        cores = None if executor else workers or default_workers()
        say(estimate_job(job, remaining, rng, cores).describe(cores))
    for experiment in job.experiments:
        s = experiment.settings
        left = remaining[s.name]
        if not left:
            say(f"evolution {s.name}: complete ({s.repetitions} repetitions x {s.generations} generations)")
            continue
        say(
            f"evolution {s.name}: mu {s.population_size} + lambda {s.offspring_size}, {s.generations} "
            f"generations, {s.repetitions} repetitions, {s.duration:g} s in {s.physics!r} physics "
            f"({left} evaluations to go)"
        )
        run_experiment(
            s, db, seed=experiment.seed, workers=workers, executor=executor, resume=True, progress=progress
        )


def _choose(job: JobSettings, store: Store, say: Say) -> None:
    selection = job.selection
    for name in job.names:
        with store.session() as session:
            kept = chosen_agents(session, find_experiment(session, name).id)
        if kept:
            say(f"selection {name}: kept the {len(kept)} agents already chosen")
            continue
        chosen = choose_agents(
            store,
            name,
            n=selection.n,
            top=selection.top,
            min_distance=selection.min_distance,
            scaling=selection.scaling,
        )
        say(f"selection {name}: {len(chosen.chosen)} agents chosen of {chosen.candidates} final individuals")


def _steer(
    job: JobSettings, store: Store, folder: JobFolder, say: Say, progress: bool
) -> list[SteeringSummary]:
    """Steer every experiment's agents and export their runs to its trajectory folder."""
    summaries = []
    for name in job.names:
        summary = run_steering(
            store,
            name,
            job.steering.gains,
            replicates=job.steering.replicates,
            input_hinge=job.steering.input_hinge,
            physics=job.physics,
            duration=job.steering.duration,
            export=folder.trajectories(name),
            progress=progress,
        )
        say(
            f"steering {name} ({summary.setup.describe()}): {summary.ran} runs simulated, "
            f"{summary.already_stored} already stored, {len(summary.failures)} failed"
        )
        summaries.append(summary)
    return summaries


def _calibrate(
    job: JobSettings, store: Store, say: Say, progress: bool
) -> dict[str, CalibrationResult | None]:
    """Calibrate every experiment's agents (``job.calibration``; None for each when it has none)."""
    c = job.calibration
    results: dict[str, CalibrationResult | None] = dict.fromkeys(job.names)
    if c is None:
        return results
    for name in job.names:
        with tqdm(unit="run", desc=f"calibrate {name}", disable=not progress) as bar:
            result = run_calibration(
                store, name, c.design, physics=job.physics, duration=c.duration, progress=bar.update
            )
        found = CalibrationOutcome.of(result)
        say(
            f"calibration {name} ({result.setup.describe()}): {result.ran} runs simulated, "
            f"{result.already_stored} already stored; {found.describe()}"
        )
        results[name] = result
    return results


def _goto(job: JobSettings, store: Store, say: Say, progress: bool) -> dict[str, GotoSummary | None]:
    """Send every experiment's agents to targets (``job.goto``; None for each without it, or for an
    experiment none of whose agents has an evolved channel or a qualified calibration: a note says so)."""
    settings = job.goto
    results: dict[str, GotoSummary | None] = dict.fromkeys(job.names)
    if settings is None:
        return results
    for name in job.names:
        try:
            summary = run_goto_eval(
                store, name, design=settings.design, replicates=settings.replicates, progress=progress
            )
        except MorphevoError as exc:
            if getattr(exc, "resumable", False):  # a store failure: the job stops, to be continued
                raise
            say(f"goto {name}: not evaluated: {exc}")
            continue
        say(
            f"goto {name}: {summary.ran} runs simulated, {summary.already_stored} already stored; "
            f"{GotoOutcome.of(summary).describe()}"
        )
        results[name] = summary
    return results


def _verdict_counts(export: Export, replicates: int) -> tuple[dict[str, int], dict[str, int]]:
    """The verdict counts (word -> count) of an exported folder: the statistical verdict with
    replicates, the single-run verdict (criterion ``lateral``) with one run per gain; and with
    replicates the command verdict counts (else empty)."""
    data = read_steering_folder(export.folder)
    if replicates > 1:
        found = Counter(str(v.verdict) for v in steering_significance(data))
        turns = Counter(str(v.verdict) for v in command_verdicts(data))
        verdicts = {str(word): found[str(word)] for word in SteeringVerdict}
        return verdicts, {str(word): turns[str(word)] for word in CommandVerdict}
    found = Counter(str(v.verdict) for v in steering_verdicts(data))
    return {str(word): found[str(word)] for word in Verdict}, {}


def _outcome(
    store: Store,
    folder: JobFolder,
    summary: SteeringSummary,
    calibration: CalibrationResult | None,
    goto: GotoSummary | None,
) -> ExperimentOutcome:
    """An experiment's outcome; its verdicts from the robots exported with every run."""
    name = summary.experiment
    with store.session() as session:
        chosen = [a.individual_id for a in chosen_agents(session, find_experiment(session, name).id)]
    best = max(fitness for _, fitness in _last_generations(store, name).values())
    export = summary.export
    exported = export is not None and export.robots
    verdicts, commands = _verdict_counts(export, summary.replicates) if exported else ({}, {})
    kind = "lateral" if summary.replicates == 1 else f"statistical, {summary.replicates} replicates"
    notes = summary.notes + [f"failed: {f}" for f in summary.failures] + (export.notes if export else [])
    if calibration is not None:
        notes += [f"calibration: {note}" for note in calibration.notes]
    return ExperimentOutcome(
        name,
        best,
        chosen,
        verdicts,
        kind,
        commands,
        None if calibration is None else CalibrationOutcome.of(calibration),
        None if goto is None else GotoOutcome.of(goto),
        folder.trajectories(name),
        folder.figures(name),
        notes,
    )


def run_job(
    job: JobSettings,
    out_dir: str | Path,
    *,
    workers: int | None = None,
    executor: Executor | None = None,
    progress: bool = False,
    say: Say = lambda _: None,
) -> JobOutcome:
    """Run (or continue) ``job`` into the folder ``out_dir`` and return its outcome.

    Evaluations run on ``executor`` when given (e.g. Dask's), else on ``workers`` local processes (one
    per core by default); steering runs one after another here. ``say`` gets one line per stage,
    ``progress`` shows progress bars. A folder that cannot hold the job raises ``MorphevoError`` before
    anything is written.
    """
    started = time.perf_counter()
    folder = check_folder(job, out_dir)
    prepare_folder(folder, job)
    db = str(folder.database)
    store = open_store(db)
    try:
        with contextlib.ExitStack() as locks:
            for name in job.names:  # one job at a time writes these experiments
                locks.enter_context(writing(store, name))
            _evolve(job, store, db, workers, executor, say, progress)
            _choose(job, store, say)
            summaries = _steer(job, store, folder, say, progress)
            calibrations = _calibrate(job, store, say, progress)
            gotos = _goto(job, store, say, progress)
            say(f"report: {folder.report}")
            write_report(
                store,
                folder.path,
                job.names,
                seed=job.seed,
                progress=progress,
                job=job.to_dict(),
                elapsed_s=time.perf_counter() - started,
            )
            outcomes = [
                _outcome(store, folder, s, calibrations[s.experiment], gotos[s.experiment]) for s in summaries
            ]
    finally:
        store.close()
    return JobOutcome(job, folder, outcomes, time.perf_counter() - started)
