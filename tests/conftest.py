"""What the tests share: services (PostgreSQL, offscreen OpenGL), the session's evolved stores, synthetic
trajectory folders, random body trees, a constant-target brain, and one closing line naming every skip.

Test files import helpers from here (``from tests.conftest import ...``), never from each other; fixtures
are used by name.
"""

from __future__ import annotations

import hashlib
import math
import os
import shutil
import sqlite3
import tempfile
import uuid
import warnings
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from functools import partial
from pathlib import Path

import numpy as np
import pytest
from hypothesis import strategies as st
from sqlalchemy import create_engine, make_url, select

from morphevo.analysis.trajectories import write_run
from morphevo.body.measures import PAPER_MEASURES
from morphevo.evolve.run import run_experiment
from morphevo.evolve.settings import preset
from morphevo.sim.controller import Sensors
from morphevo.steering.choose import choose_agents
from morphevo.steering.steer import run_steering
from morphevo.store.db import open_store
from morphevo.store.schema import RESULT_TABLES, Base

# --- services -------------------------------------------------------------------------------------------


def service_missing(reason: str) -> None:
    """Skip the test for want of a service, with ``reason``; under ``CI=true`` fail instead."""
    if os.environ.get("CI") == "true":
        pytest.fail(f"CI=true needs every service: {reason}")
    pytest.skip(reason)


@pytest.fixture(scope="session")
def postgres_server():
    """The SQLAlchemy URL of a PostgreSQL server for the session's tests.

    ``MORPHEVO_TEST_POSTGRES_URL`` where set; else a real PostgreSQL 16 from the ``pgserver`` wheel, started
    in a temporary folder (about 3 s) and deleted afterwards. As root, pgserver runs the server as a system
    user ``pgserver`` it creates (PostgreSQL refuses to run as root).
    """
    url = os.environ.get("MORPHEVO_TEST_POSTGRES_URL")
    if url:
        yield url
        return
    try:
        with warnings.catch_warnings():  # platformdirs: "XDG_RUNTIME_DIR is not set" (it uses /tmp)
            warnings.simplefilter("ignore")
            import pgserver
    except ImportError:
        service_missing(
            "PostgreSQL: pgserver has no wheel for this Python or platform (CPython 3.9-3.12 on x86_64 "
            "Linux, macOS, Windows); set MORPHEVO_TEST_POSTGRES_URL to a server of your own"
        )
    folder = Path(tempfile.mkdtemp(prefix="morphevo-pg-"))
    try:
        server = pgserver.get_server(folder, cleanup_mode="delete")
    except Exception as exc:  # any failure to start means: no PostgreSQL here
        shutil.rmtree(folder, ignore_errors=True)
        service_missing(f"PostgreSQL: pgserver could not start a server ({type(exc).__name__}: {exc})")
    try:
        yield make_url(server.get_uri()).set(drivername="postgresql+psycopg").render_as_string(False)
    finally:
        server.cleanup()


@pytest.fixture
def postgres_url(postgres_server):
    """A URL into a fresh schema of the session's PostgreSQL server, dropped afterwards."""
    schema = f"test_{uuid.uuid4().hex[:12]}"
    admin = create_engine(postgres_server)
    with admin.begin() as connection:
        connection.exec_driver_sql(f'CREATE SCHEMA "{schema}"')
    try:
        url = make_url(postgres_server).update_query_dict({"options": f"-csearch_path={schema}"})
        yield url.render_as_string(False)
    finally:
        with admin.begin() as connection:
            connection.exec_driver_sql(f'DROP SCHEMA "{schema}" CASCADE')
        admin.dispose()


@pytest.fixture(scope="session")
def offscreen_gl() -> None:
    """Offscreen OpenGL (EGL or OSMesa, as ``MUJOCO_GL`` says) works here; else the test skips (CI fails)."""
    from morphevo.errors import MorphevoError
    from morphevo.render import gl_context

    try:
        gl_context(1, 1).free()
    except MorphevoError as exc:
        service_missing(f"offscreen OpenGL: {exc}")


# --- the one closing line -------------------------------------------------------------------------------


def pytest_terminal_summary(terminalreporter: pytest.TerminalReporter) -> None:
    """One line naming what was skipped and why (or that nothing was)."""
    if terminalreporter.config.option.collectonly:
        return
    reasons: Counter[str] = Counter()
    for report in terminalreporter.stats.get("skipped", []):
        reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else str(report.longrepr)
        reasons[reason.removeprefix("Skipped: ")] += 1
    if not reasons:
        terminalreporter.write_line("morphevo: nothing skipped")
        return
    parts = "; ".join(f"{n} x {reason}" for reason, n in reasons.most_common())
    terminalreporter.write_line(f"morphevo: skipped {reasons.total()}: {parts}")


# --- the session's study stores (real SQLite files of a real ``tiny`` run) --------------------------------

#: The experiment every study test starts from: the ``tiny`` preset (2 repetitions of 3) with this seed.
EXPERIMENT = "study"
SEED = 1
#: The gains and duration (s) of the session's steered store.
GAINS = (-0.05, 0.0, 0.05)
DURATION = 1.0
_BUILT: dict[str, Path] = {}


def tiny_store(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An SQLite store holding the evolved ``tiny`` experiment (built once per session; do not write)."""
    if "evolved" not in _BUILT:
        path = tmp_path_factory.mktemp("evolved") / "evolved.db"
        with ThreadPoolExecutor(2) as pool:  # threads: no worker processes to start
            run_experiment(
                preset("tiny").replace(name=EXPERIMENT), str(path), seed=SEED, executor=pool, progress=False
            )
        _BUILT["evolved"] = path
    return _BUILT["evolved"]


def chosen_store(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The ``tiny`` store with its agents chosen (paper defaults); built once per session, do not write."""
    choose = partial(choose_agents, experiment=EXPERIMENT)
    return _derived_store("chosen", tiny_store, choose, tmp_path_factory)


def steered_store(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The chosen store with every agent steered with ``GAINS`` for ``DURATION`` s; do not write."""

    def steer(store) -> None:
        run_steering(store, EXPERIMENT, GAINS, duration=DURATION)

    return _derived_store("steered", chosen_store, steer, tmp_path_factory)


def _derived_store(name: str, source, step, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A copy of the ``source`` store that ``step`` wrote into; made once per session under ``name``."""
    if name not in _BUILT:
        path = copy_store(source(tmp_path_factory), tmp_path_factory.mktemp(name))
        store = open_store(path, create=False)
        try:
            step(store)
        finally:
            store.close()
        _BUILT[name] = path
    return _BUILT[name]


def copy_store(source: Path, folder: Path, name: str = "study.db") -> Path:
    """A private copy of a store file, to write into."""
    folder.mkdir(parents=True, exist_ok=True)
    return Path(shutil.copyfile(source, folder / name))


def digest(path: Path) -> str:
    """The SHA-256 of a file: equal before and after means the database was not touched."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def result_rows(url) -> dict[str, list[tuple]]:
    """Every row of every result table (all but ``run_log``), by primary key."""
    store = open_store(url, create=False)
    try:
        with store.engine.connect() as connection:
            return {
                name: [
                    tuple(v.tobytes() if isinstance(v, np.ndarray) else v for v in row)
                    for row in connection.execute(
                        select(table).order_by(*Base.metadata.tables[name].primary_key.columns)
                    )
                ]
                for name, table in ((n, Base.metadata.tables[n]) for n in RESULT_TABLES)
            }
    finally:
        store.close()


def committed_generations(path) -> int:
    """Generations committed so far in an SQLite file another process is writing (0 before any)."""
    try:
        with sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=5) as connection:
            return connection.execute("select count(*) from generation").fetchone()[0]
    except sqlite3.OperationalError:
        return 0


# --- trajectory folders: the published data and synthetic robots -----------------------------------------

PAPER_DATA = Path(__file__).resolve().parents[1] / "data" / "paper"


def measures_of(seed: int) -> dict[str, float]:
    """Nine distinct measure values for a synthetic robot."""
    rng = np.random.default_rng(seed)
    return {name: float(value) for name, value in zip(PAPER_MEASURES, rng.uniform(0, 1, 9), strict=True)}


def arc(turn_rate: float, speed: float = 0.1, heading0: float = 0.0, n: int = 151):
    """A path at constant speed (m/s) and turn rate (rad/s) from the origin, sampled at 5 Hz: t, x, y, yaw."""
    t = np.arange(n) / 5.0
    heading = heading0 + turn_rate * t
    if turn_rate == 0:
        x, y = speed * t * math.cos(heading0), speed * t * math.sin(heading0)
    else:
        x = speed / turn_rate * (np.sin(heading) - math.sin(heading0))
        y = -speed / turn_rate * (np.cos(heading) - math.cos(heading0))
    return t, x, y, heading


def write_robot(
    folder: Path,
    robot_id: str,
    turn_rates: dict[float, float],
    measures: dict[str, float],
    speed: float = 0.1,
    heading0: float = 0.0,
    with_s: bool = False,
) -> None:
    """One synthetic robot: per gain, an arc with that turn rate; s = gain * sin(t) where asked."""
    for gain, turn_rate in turn_rates.items():
        t, x, y, heading = arc(turn_rate, speed, heading0)
        s = gain * np.sin(t) if with_s else None
        write_run(folder, robot_id, gain, t=t, x=x, y=y, heading=heading, measures=measures, s=s)


def write_synthetic_folder(folder: Path, with_s: bool = False) -> Path:
    """Robots 1 (positive gain turns left), 2 (swapped: it turns right) and 3 (every gain turns left)."""
    write_robot(folder, "1", {-0.05: -0.05, 0.0: 0.0, 0.05: 0.05}, measures_of(1), with_s=with_s)
    write_robot(
        folder, "2", {-0.05: 0.08, 0.0: 0.0, 0.05: -0.03}, measures_of(2), heading0=2.5, with_s=with_s
    )
    write_robot(
        folder, "3", {-0.05: 0.02, 0.0: 0.01, 0.05: 0.04}, measures_of(3), heading0=-1.0, with_s=with_s
    )
    return folder


# --- random body trees and a constant-target brain ------------------------------------------------------

#: Faces each kind has.
_FACES = {
    "core": ("front", "back", "right", "left"),
    "brick": ("front", "right", "left"),
    "hinge": ("front",),
}
#: One defect a body file must refuse, planted in a random module (or none).
_DEFECTS = {
    "kind": lambda node: node.update(type="wheel"),
    "face": lambda node: node["children"].update(top={"type": "brick"}),
    "rotation": lambda node: node.update(rotation=45),
    "core": lambda node: node.update(type="core"),
}


@st.composite
def body_trees(draw, max_modules: int = 16) -> dict:
    """Random body trees in body-file form: a core and up to ``max_modules`` bricks and hinges below it.

    Random growth makes some overlap or leave the plane; a third carry one planted defect as well
    (an unknown kind or face, a rotation of 45 degrees, a second core).
    """
    budget = [draw(st.integers(0, max_modules))]
    nodes: list[dict] = []

    def grow(kind: str) -> dict:
        node: dict = {"type": kind, "children": {}}
        if kind != "core" and draw(st.booleans()):
            node["rotation"] = draw(st.sampled_from([0, 90, 180, 270]))
        for face in _FACES[kind]:
            if budget[0] > 0 and draw(st.integers(0, 2)) > 0:
                budget[0] -= 1
                node["children"][face] = grow(draw(st.sampled_from(["brick", "hinge", "hinge"])))
        nodes.append(node)
        return node

    tree = grow("core")
    defect = draw(st.sampled_from([None, None, *_DEFECTS]))
    if defect is not None:
        _DEFECTS[defect](draw(st.sampled_from(nodes)))
    return tree


class ConstantController:
    """Holds every hinge at one target and records what it sensed; reports s = t when asked to."""

    def __init__(self, targets: np.ndarray, report_s: bool) -> None:
        self.targets = targets
        self.report_s = report_s
        self.sensed: list[Sensors] = []

    @property
    def sensory_value(self) -> float:
        return self.sensed[-1].t if self.report_s else math.nan

    def control(self, sensors: Sensors, dt: float) -> np.ndarray:
        self.sensed.append(sensors)
        return self.targets


class ConstantBrain:
    """A brain whose controllers hold constant targets; keeps its last controller for inspection."""

    def __init__(self, targets, report_s: bool = False) -> None:
        self.targets = np.asarray(targets, dtype=float)
        self.report_s = report_s
        self.last: ConstantController | None = None

    @property
    def num_hinges(self) -> int:
        return len(self.targets)

    def controller(self) -> ConstantController:
        self.last = ConstantController(self.targets, self.report_s)
        return self.last


def diverging_simulator(body):
    """A simulator of ``body`` whose servos are a billion times too stiff and unlimited in force: any motion
    blows the integration up (MuJoCo warns of a bad qacc and resets)."""
    from morphevo.sim.simulate import Simulator

    simulator = Simulator(body)
    simulator.model.actuator_gainprm[:, 0] = 1e9
    simulator.model.actuator_biasprm[:, 1] = -1e9
    simulator.model.actuator_forcelimited[:] = 0
    return simulator
