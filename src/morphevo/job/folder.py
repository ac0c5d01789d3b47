"""The output folder of a job: where everything lies, and the checks that it can hold this job.

``DIR/job.json`` records the job (its settings as plain data), ``DIR/morphevo.sqlite`` is its store.
Re-running a job into its folder continues it; a folder holding another job (other experiments, other
settings or another seed, recorded or stored) is refused before anything is written.
"""

from __future__ import annotations

import contextlib
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from morphevo.errors import MorphevoError
from morphevo.evolve.settings import EvolutionSettings
from morphevo.files import check_output_folder, read_json
from morphevo.job.settings import JobSettings
from morphevo.store.db import experiments, open_store

#: The store's file name in the folder.
DATABASE = "morphevo.sqlite"
#: The job record's file name in the folder.
RECORD = "job.json"


@dataclass(frozen=True)
class JobFolder:
    """The paths of a job's output folder."""

    path: Path

    @property
    def database(self) -> Path:
        return self.path / DATABASE

    @property
    def record(self) -> Path:
        return self.path / RECORD

    @property
    def report(self) -> Path:
        return self.path / "report.html"

    def figures(self, experiment: str) -> Path:
        """The folder of an experiment's figures (the report's)."""
        return self.path / experiment

    def trajectories(self, experiment: str) -> Path:
        """The trajectory folder of an experiment's steering runs (published layout)."""
        return self.path / "trajectories" / experiment


def _flat(data: Any, prefix: str = "") -> dict[str, Any]:
    """Nested tables and lists as ``a.b[0].c`` -> value."""
    if isinstance(data, dict):
        return {
            k: v
            for key, value in data.items()
            for k, v in _flat(value, f"{prefix}.{key}" if prefix else key).items()
        }
    if isinstance(data, list) and any(isinstance(item, dict) for item in data):
        return {k: v for i, item in enumerate(data) for k, v in _flat(item, f"{prefix}[{i}]").items()}
    return {prefix: data}


def _differences(old: dict[str, Any], new: dict[str, Any]) -> str:
    before, after = _flat(old), _flat(new)

    def shown(values: dict[str, Any], key: str) -> str:
        return repr(values[key]) if key in values else "(none)"

    keys = [k for k in {**before, **after} if shown(before, k) != shown(after, k)]
    return ", ".join(f"{k} {shown(before, k)} -> {shown(after, k)}" for k in keys)


def _check_record(folder: JobFolder, job: JobSettings) -> None:
    if not folder.record.exists():
        return
    try:
        recorded = read_json(folder.record, "job record")
    except MorphevoError as exc:
        raise MorphevoError(f"{folder.record} is not a job record: {exc}") from None
    with contextlib.suppress(MorphevoError):  # an earlier version's record reads as the job it ran
        recorded = JobSettings.from_dict(recorded).to_dict()
    if recorded != job.to_dict():
        name = recorded.get("name") if isinstance(recorded, dict) else None
        raise MorphevoError(
            f"{folder.path} holds the job {name!r} with other settings "
            f"({_differences(recorded if isinstance(recorded, dict) else {}, job.to_dict())}); "
            "re-run it with its own options to continue it, or choose another --out"
        )


def _check_database(folder: JobFolder, job: JobSettings) -> None:
    """Refuse a store holding experiments that are not this job's, as this job would run them."""
    if not folder.database.exists() or folder.database.stat().st_size == 0:
        return
    store = open_store(folder.database, create=False)
    try:
        with store.session() as session:
            stored = experiments(session)
    finally:
        store.close()
    own = {e.settings.name: e for e in job.experiments}
    foreign = [e.name for e in stored if e.name not in own]
    if foreign:
        raise MorphevoError(
            f"{folder.database} holds experiment(s) {', '.join(foreign)}, not of the job {job.name!r} "
            f"({', '.join(own)}): choose another --out"
        )
    for experiment in stored:
        mine = own[experiment.name]
        settings = EvolutionSettings.from_dict(experiment.settings, f"experiment {experiment.name!r}")
        changed = _differences(settings.to_dict(), mine.settings.to_dict())
        if experiment.seed != mine.seed:
            changed = ", ".join(filter(None, [changed, f"seed {experiment.seed} -> {mine.seed}"]))
        if changed:
            raise MorphevoError(
                f"{folder.database} holds experiment {experiment.name!r} with other settings ({changed}); "
                "re-run the job with the options it was started with, or choose another --out"
            )


def check_folder(job: JobSettings, out_dir: str | Path) -> JobFolder:
    """The job's folder at ``out_dir``, checked: ``MorphevoError`` (writing nothing) when it is not a
    writable folder, or holds a job record or a store of another job."""
    folder = JobFolder(Path(out_dir))
    check_output_folder(folder.path, "output folder")
    if folder.path.exists():
        _check_record(folder, job)
        _check_database(folder, job)
    return folder


def prepare_folder(folder: JobFolder, job: JobSettings) -> None:
    """Create the folder and write the job record (atomically, so a kill never leaves half a file)."""
    folder.path.mkdir(parents=True, exist_ok=True)
    temporary = folder.record.with_suffix(".json.tmp")
    temporary.write_text(json.dumps(job.to_dict(), indent=2) + "\n", encoding="utf-8")
    os.replace(temporary, folder.record)
