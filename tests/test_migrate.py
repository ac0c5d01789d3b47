"""An old store (``tests/data/store-v0.sqlite``, written by morphevo 0.1.0+g0a5890c) opens, keeps every row,
and its runs (continuous Eq. 2, lambda = 0.1) never mix with new ones."""

from __future__ import annotations

import html
import shutil
import sqlite3
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from sqlalchemy import create_engine, inspect, select

from morphevo.analysis.trajectories import read_steering_folder
from morphevo.errors import MorphevoError
from morphevo.report.page import write_report
from morphevo.steering.choose import chosen_agents
from morphevo.steering.steer import SteeringSetup, export_runs, run_steering, stored_runs
from morphevo.store.db import find_experiment, open_store
from morphevo.store.migrate import LEGACY_DYNAMICS
from morphevo.store.schema import SCHEMA_VERSION, Base, PopulationMember, SteeringRun
from tests.conftest import digest

V0 = Path(__file__).parent / "data" / "store-v0.sqlite"
GAINS = (-0.05, 0.0, 0.05)


def dump(path: Path) -> dict[str, tuple[list[str], list[tuple]]]:
    """Every table of an SQLite file: its column names and its rows in rowid order."""
    with sqlite3.connect(path) as connection:
        names = [n for (n,) in connection.execute("SELECT name FROM sqlite_master WHERE type = 'table'")]
        tables = {}
        for name in names:
            cursor = connection.execute(f'SELECT * FROM "{name}" ORDER BY rowid')
            tables[name] = ([c[0] for c in cursor.description], cursor.fetchall())
    connection.close()
    return tables


@pytest.fixture
def old(tmp_path) -> Path:
    return Path(shutil.copyfile(V0, tmp_path / "old.sqlite"))


def test_the_fixture_is_a_version_0_store():
    tables = dump(V0)
    assert "schema_version" not in tables and "replicate" not in tables["steering_run"][0]
    assert len(tables["steering_run"][1]) == 15 and len(tables["individual"][1]) > 0


def test_an_old_store_opens_keeps_every_row_and_labels_its_runs_honestly(old):
    before = dump(old)
    open_store(old, create=False).close()
    after = dump(old)
    for name, (columns, rows) in before.items():
        new_columns, new_rows = after[name]
        kept = [new_columns.index(c) for c in columns]
        assert [tuple(row[i] for i in kept) for row in new_rows] == rows, name
    columns, rows = after["steering_run"]
    added = [columns.index("replicate"), columns.index("dynamics")]
    assert {tuple(row[i] for i in added) for row in rows} == {(0, LEGACY_DYNAMICS)}
    # Every population member was scored once: its fitness is its individual's.
    columns, rows = after["population_member"]
    birth = {row[0]: row[after["individual"][0].index("fitness")] for row in after["individual"][1]}
    at = {c: columns.index(c) for c in ("individual_id", "fitness", "scores")}
    assert rows and all(row[at["fitness"]] == birth[row[at["individual_id"]]] for row in rows)
    assert {row[at["scores"]] for row in rows} == {1} and after["rescore"] == (after["rescore"][0], [])
    assert after["schema_version"] == (["version"], [(SCHEMA_VERSION,)])
    # Opened again, a current store is only read.
    migrated = digest(old)
    open_store(old).close()
    open_store(old, create=False).close()
    assert digest(old) == migrated


def test_old_runs_stay_listed_and_exportable_but_never_mix_with_new_runs(old, tmp_path):
    store = open_store(old, create=False)
    try:
        with store.session() as session:
            experiment = find_experiment(session, "tiny")
            ids = [a.individual_id for a in chosen_agents(session, experiment.id)]
        legacy, new = SteeringSetup(0, "paper", 1.0, LEGACY_DYNAMICS), SteeringSetup(0, "paper", 1.0)
        with store.session() as session:
            old_runs = stored_runs(session, ids, legacy)
        assert len(old_runs) == len(ids) * len(GAINS)
        summary = run_steering(store, "tiny", GAINS, duration=1.0)
        assert summary.setup == new and (summary.ran, summary.already_stored) == (len(old_runs), 0)
        with store.session() as session:
            new_runs = stored_runs(session, ids, new)
            assert stored_runs(session, ids, legacy).keys() == old_runs.keys()
            export = export_runs(session, experiment.id, legacy, GAINS, tmp_path / "legacy")
        assert {r.id for r in new_runs.values()}.isdisjoint(r.id for r in old_runs.values())
        assert all(r.dynamics == "continuous" for r in new_runs.values())
        data = read_steering_folder(export.folder)
        for (robot, gain), run in old_runs.items():
            assert np.array_equal(data.robots[str(robot)].runs[gain].x, run.x)
        with pytest.raises(MorphevoError, match="labels the runs of an older morphevo"):
            run_steering(store, "tiny", GAINS, duration=1.0, dynamics=LEGACY_DYNAMICS)
        # The report shows the old runs as a setup of their own, beside the new ones.
        page = html.unescape(write_report(store, tmp_path / "report").read_text())
        assert f"dynamics {LEGACY_DYNAMICS}, " in page and "dynamics continuous, " in page
    finally:
        store.close()


def test_a_store_of_a_newer_morphevo_is_refused_untouched(old):
    open_store(old).close()
    with sqlite3.connect(old) as connection:
        connection.execute("UPDATE schema_version SET version = ?", (SCHEMA_VERSION + 1,))
    connection.close()
    before = digest(old)
    with pytest.raises(MorphevoError, match=f"schema version {SCHEMA_VERSION + 1}, made by a newer morphevo"):
        open_store(old)
    assert digest(old) == before


def test_a_migration_that_fails_half_way_leaves_the_store_as_it_was(old):
    # Two runs with one key (a race of two old steers could make them): the unique key cannot be made
    # after both columns were added, and the whole upgrade rolls back.
    with sqlite3.connect(old) as connection:
        columns = [c[1] for c in connection.execute("PRAGMA table_info(steering_run)") if c[1] != "id"]
        names = ", ".join(columns)
        connection.execute(
            f"INSERT INTO steering_run ({names}) SELECT {names} FROM steering_run WHERE id = 1"
        )
    connection.close()
    before = digest(old)
    with pytest.raises(MorphevoError, match="cannot upgrade the store: two steering runs share"):
        open_store(old)
    assert digest(old) == before and "schema_version" not in dump(old)


def test_two_processes_opening_one_old_store_migrate_it_once(old, tmp_path):
    code = (
        "import sys; from morphevo.store.db import open_store; open_store(sys.argv[1], create=False).close()"
    )
    processes = [subprocess.Popen([sys.executable, "-c", code, str(old)]) for _ in range(2)]
    assert [p.wait() for p in processes] == [0, 0]
    alone = Path(shutil.copyfile(V0, tmp_path / "alone.sqlite"))
    open_store(alone, create=False).close()
    assert dump(old) == dump(alone)


def test_an_old_postgresql_store_is_migrated_keeping_every_row(postgres_url, tmp_path):
    """The rows of ``tests/data/store-v0.sqlite`` (written by morphevo 0.1.0+g0a5890c) in a PostgreSQL
    store of that version's schema: the current schema less what versions 1 and 2 added."""
    old = Path(shutil.copyfile(V0, tmp_path / "v0.sqlite"))
    open_store(postgres_url).close()
    source, target = create_engine(f"sqlite:///{old}"), create_engine(postgres_url)
    added = {"steering_run": {"replicate", "dynamics"}, "population_member": {"fitness", "scores"}}
    with target.begin() as connection, source.connect() as reading:
        old_tables = set(inspect(reading).get_table_names())
        new_tables = [t.name for t in reversed(Base.metadata.sorted_tables) if t.name not in old_tables]
        assert {"schema_version", "calibration"} <= set(new_tables)
        for name in new_tables:
            connection.exec_driver_sql(f"DROP TABLE {name}")
        connection.exec_driver_sql("DROP INDEX steering_run_key")
        connection.exec_driver_sql("ALTER TABLE steering_run DROP COLUMN replicate, DROP COLUMN dynamics")
        connection.exec_driver_sql("ALTER TABLE population_member DROP COLUMN fitness, DROP COLUMN scores")
        for table in Base.metadata.sorted_tables:
            if table.name in new_tables:
                continue
            columns = [c for c in table.columns if c.name not in added.get(table.name, ())]
            rows = [dict(row._mapping) for row in reading.execute(select(*columns))]
            if rows:
                connection.execute(table.insert(), rows)
            if "id" in table.c:
                connection.exec_driver_sql(
                    f"SELECT setval(pg_get_serial_sequence('{table.name}', 'id'), "
                    f"(SELECT coalesce(max(id), 1) FROM {table.name}))"
                )
    source.dispose()
    target.dispose()
    migrated, alone = open_store(postgres_url, create=False), open_store(old, create=False)
    try:
        for store in (migrated, alone):
            run_steering(store, "tiny", (0.0,), duration=0.2)
        contents = []
        for store in (migrated, alone):
            with store.session() as session:
                runs = session.scalars(select(SteeringRun).order_by(SteeringRun.id)).all()
            contents.append(
                [
                    (r.id, r.gain, r.replicate, r.dynamics, r.failure, None if r.x is None else r.x.tobytes())
                    for r in runs
                ]
            )
        # Every old row, labelled, then the new run of each agent with the very ids SQLite gives.
        assert contents[0] == contents[1] and len(contents[0]) == 18
        assert {row[2:4] for row in contents[0][:15]} == {(0, LEGACY_DYNAMICS)}
        assert {row[3] for row in contents[0][15:]} == {"continuous"}
        members = []
        for store in (migrated, alone):
            with store.session() as session:
                rows = session.scalars(select(PopulationMember).order_by(PopulationMember.individual_id))
                members.append([(m.individual_id, m.fitness, m.scores, m.individual.fitness) for m in rows])
        assert members[0] == members[1] and all(m[1] == m[3] and m[2] == 1 for m in members[0])
    finally:
        migrated.close()
        alone.close()
