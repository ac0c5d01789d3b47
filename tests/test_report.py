"""The study's HTML report, from real stores: it reads on its own (a summary figure first, then the counts;
every word defined once in the glossary and linked where it is used; no explanation said twice; settings
below the results; uninformative intervals flagged, n/a explained), it is valid and self-contained, and
it renders in headless Chromium with every image decoded and no console error; goto evaluations stored
are shown; and its partial states."""

from __future__ import annotations

import re
from collections import Counter

import numpy as np
from sqlalchemy import delete, text

from morphevo.analysis.trajectories import read_steering_folder, write_run
from morphevo.analysis.verdicts import Verdict, steering_verdicts
from morphevo.body.measures import PAPER_MEASURES
from morphevo.cli import main
from morphevo.goto.agent import Choice
from morphevo.goto.evaluate import GOAL_DIRECTIONS, GotoDesign, run_goto_eval
from morphevo.goto.evaluate import TABLES as GOTO_TABLES
from morphevo.job.settings import job_preset
from morphevo.report.html import slug
from morphevo.report.page import write_report
from morphevo.report.steering import SetupDigest, analyse_setup
from morphevo.report.terms import SINGLE_RUN, VERDICT_MEANINGS
from morphevo.steering.choose import chosen_agents
from morphevo.steering.steer import run_steering
from morphevo.store.db import open_store
from morphevo.store.schema import SteeringRun
from tests.browser import check_page
from tests.conftest import EXPERIMENT, GAINS, chosen_store, copy_store, digest, steered_store, tiny_store
from tests.html_check import check_html, check_said_once

PARTS = (
    "Summary",
    "Steering verdicts",
    "Headline correlations",
    "Experiment study",
    "Fig. 5",
    "Figs. 8-9",
    "Fig. 6",
    "Figs. 10, 12",
    "Figs. 11, 13",
    "Table I",
    "verdicts (one run per gain)",
    "Settings",
    "Settings of study",
    "Glossary",
)
FIGURES = ("fitness", "chosen-bodies", "sensory-input", "paths", "correlations", "cascade")
#: The steering setup of the session's steered store, as the report's tables show it.
SETUP = 'input hinge 0, dynamics continuous, physics <a href="#term-physics-paper">paper</a>, 1 s per run'


def _report(db, out, **options):
    store = open_store(db, create=False)
    try:
        return write_report(store, out, **options).read_text(encoding="utf-8")
    finally:
        store.close()


def _cells(row: str) -> list[str]:
    return re.findall(r"<t[dh][^>]*>(.*?)</t[dh]>", row)


def _row(text: str, *first: str) -> str:
    """The table row whose first cells are ``first`` (text or numbers)."""
    start = re.compile("".join(f'<td(?: class="num")?>{re.escape(cell)}</td>' for cell in first))
    return next(r for r in text.split("<tr>") if start.match(r))


def _summary(text: str) -> str:
    """The summary chapter: from its heading to the first experiment's."""
    return text.split('<h2 id="summary">')[1].split('<h2 id="experiment-')[0]


def test_the_report_reads_on_its_own_and_renders(tmp_path_factory, tmp_path, capsys):
    db = copy_store(steered_store(tmp_path_factory), tmp_path)
    before = digest(db)
    out = tmp_path / "report"
    assert main(["report", "--db", str(db), "--out", str(out), "--quiet"]) == 0
    page = out / "report.html"
    assert capsys.readouterr().out.strip() == f"wrote {page}"
    assert digest(db) == before  # the report only reads the store
    text = page.read_text(encoding="utf-8")
    parts = check_html(text)  # valid HTML5, self-contained, every image decodes, every figure captioned
    assert len(parts.images) == len(FIGURES) + 1  # and the summary's figure
    assert all(len(caption.split()) >= 15 for caption in parts.captions)  # each figure explained
    headings = [re.sub(r"<[^>]+>", "", h) for h in re.findall(r"<h[23] id=[^>]*>(.*?)</h[23]>", text)]
    assert headings[0] == "Summary" and all(any(p in h for h in headings) for p in PARTS)
    # The summary opens with its figure, the counts after it; the settings follow every result.
    summary = _summary(text)
    assert summary.index("<figure") < summary.index("<table") and "At a glance" in summary
    settings = text.index('<h2 id="settings">')
    assert text.rindex("<figure") < settings and "setting</th>" not in text[:settings]
    assert "evaluation duration (simulated)</td><td>0.6 s" in text[settings:]
    # Every word is defined once, in the glossary at the end, and linked where it is used; no sentence of
    # 80 characters or more is said twice.
    glossary = check_said_once(text)
    assert (
        glossary["term-physics-paper"]
        == "physics: integrator RK4, timestep 1 ms, control 20 Hz (morphevo presets)"
    )
    # The summary's verdict counts are the verdicts of the exported folder, by the primary criterion.
    folder = out / EXPERIMENT
    (trajectories,) = folder.glob("steering-*/trajectories")
    data = read_steering_folder(trajectories)
    counts = Counter(v.verdict for v in steering_verdicts(data, "lateral"))
    row = _row(summary, "study", SETUP)
    n = len(data.robots)
    single = [str(counts[v]) for v in Verdict]
    assert _cells(row)[2:] == [
        "-0.05, 0, 0.05",
        "1",
        f"{n} of {n}",
        *single,
        *["-"] * 3,
    ]  # no replicates: no verdict over them
    # Each verdict word links to its definition: in the summary's header and in the verdicts table.
    verdicts = text.split("verdicts (one run per gain)</h3>")[1].split("<h")[0]
    for word in Verdict:
        key = f"term-single-run-{slug(word)}"
        assert glossary[key] == VERDICT_MEANINGS[SINGLE_RUN][word]
        assert f'one run: <a href="#{key}">{word}</a></th>' in summary
    for verdict in steering_verdicts(data, "lateral"):
        link = f'<a href="#term-single-run-{slug(verdict.verdict)}">{verdict.verdict}</a>'
        assert f"<td>{link}</td>" in _row(verdicts, verdict.robot_id)
    # One run per gain: no statistical verdict, no calibration, no goto.
    assert "verdicts over replicates" not in text and "calibrat" not in text.lower() and "goto" not in text
    assert 'verdict (<a href="#term-criterion-lateral">lateral</a>, primary)' in verdicts
    # Fewer than 6 robots: Table I's intervals are flagged as uninformative, with the reason once.
    assert n < 6 and 'are <a href="#term-uninformative">uninformative</a>' in summary
    assert "]†</td>" in text and "two distinct robots has r = ±1" in glossary["term-uninformative"]
    assert sorted(p.stem for p in folder.rglob("*.png")) == sorted(FIGURES)
    store = open_store(db, create=False)
    with store.session() as session:
        robots = [str(agent.individual_id) for agent in chosen_agents(session, 1)]
    store.close()
    assert all(f"individual {robot}" in text for robot in robots)
    assert len(list(trajectories.iterdir())) == len(robots) * len(GAINS)
    check = check_page(page, height=3000)
    assert check.console_errors == []
    assert check.images_total == len(FIGURES) + 1 and check.images_loaded == check.images_total
    dark = (check.screenshot[..., :3] < 0.9).any(axis=-1)
    assert dark.mean() > 0.02  # not blank: text and figures cover the page


def test_a_stored_goto_evaluation_is_reported(tmp_path_factory, tmp_path):
    """A real goto evaluation (one agent, 1-s runs) in a real SQLite store: its success table and paths in
    the experiment's chapter, its counts in the summary, every word still defined once."""
    db = copy_store(steered_store(tmp_path_factory), tmp_path)
    store = open_store(db, create=False)
    try:
        with store.session() as session:
            robot = chosen_agents(session, 1)[0].individual_id
        design = GotoDesign(duration=1.0, distance_duration=1.0, min_distance=0.0)
        stored = run_goto_eval(
            store, EXPERIMENT, design=design, replicates=1, robots=[robot], choice=Choice(0, 0.1, "given")
        )
    finally:
        store.close()
    (result,) = stored.results
    out = tmp_path / "report"
    text = _report(db, out)
    check_html(text)
    check_said_once(text)
    chapter = text.split('<h2 id="study-steering-to-a-target-goto">')[1].split('<h2 id="settings">')[0]
    row = _row(chapter, str(robot))
    reached = [result.successes(result.feedback), result.successes(result.open_loop)]
    assert _cells(row)[4:6] == [f"{n} of 8" for n in reached]
    assert f"goto-{stored.evaluation_id}.png" in [p.name for p in (out / EXPERIMENT).glob("*.png")]
    assert chapter.count("<figure") == 1 and '<a href="#term-goto-reached">reached</a>' in chapter
    goal = [f"{int(n >= GOAL_DIRECTIONS)} of 1" for n in reached]
    summary = _summary(text)
    assert _cells(_row(summary.split('<h3 id="goto">')[1], EXPERIMENT))[2:] == ["1", *goal]
    assert "Below a panel, where stored: the goto directions" in summary


def test_a_store_older_than_the_goto_tables_reports_without_them(tmp_path_factory, tmp_path):
    db = copy_store(chosen_store(tmp_path_factory), tmp_path)
    store = open_store(db, create=False)
    try:
        with store.engine.begin() as connection:
            for table in reversed(GOTO_TABLES):
                connection.execute(text(f"DROP TABLE {table.name}"))
    finally:
        store.close()
    before = digest(db)
    page = _report(db, tmp_path / "report")
    assert "goto" not in page and digest(db) == before
    check_html(page)


def _robot(folder, robot, turns, measures):
    """A robot walking 1 m along x in 1 s, bending left by ``turns[gain]`` m at the end."""
    t = np.linspace(0, 1, 6)
    for gain, turn in turns.items():
        y = turn * t**2
        write_run(
            folder, robot, gain, t=t, x=t, y=y, heading=np.arctan2(2 * turn * t, 1.0), measures=measures
        )


def test_table_i_explains_na_and_flags_small_intervals(tmp_path):
    folder = tmp_path / "runs"
    base = {name: 0.5 for name in PAPER_MEASURES}
    _robot(folder, "1", {-0.05: -0.1, 0.0: 0.0, 0.05: 0.2}, {**base, "coverage": 0.1})
    _robot(folder, "2", {-0.05: 0.1, 0.0: 0.0, 0.05: -0.1}, {**base, "coverage": 0.3})
    _robot(folder, "3", {-0.05: 0.1, 0.0: 0.05, 0.05: 0.2}, {**base, "coverage": 0.2})
    digest_ = SetupDigest("setup", GAINS, 3)
    sections = analyse_setup(read_steering_folder(folder), tmp_path / "figures", 0, digest_, "synthetic")
    titles = [s.title for s in sections]
    assert titles == [
        "Figs. 10, 12: paths and θ",
        "Figs. 11, 13: per-robot correlations",
        "Table I: correlation cascade",
        "verdicts (one run per gain)",
    ]
    cascade = sections[2]
    # x = t at every gain: no robot has a defined r(gain, Final X); every measure but coverage is constant.
    na = "[n/a](#term-table-i-na)"
    assert cascade.notes[1].startswith(f"In synthetic, {na} in every row of Final X (0): fewer than 2 robots")
    constant = [n for n in cascade.notes if n.endswith(": it is 0.500 for all 3 robots used.")]
    assert len(constant) == len(PAPER_MEASURES) - 1
    assert all(f"is {na} in Final Y, Final θ, Final heading" in n for n in constant)
    assert "[uninformative](#term-uninformative) (67%)" in cascade.notes[0]
    (table,) = cascade.tables
    coverage = next(row for row in table.rows if row[0] == "coverage")
    assert coverage[1] == "n/a" and all(cell.endswith("]†") for cell in coverage[2:])
    assert all(h.measure == "coverage" for h in digest_.headlines) and len(digest_.headlines) == 3
    assert digest_.verdicts["lateral"] == {"as intended": 1, "swapped": 1, "not bounded": 1}
    assert digest_.single == {"1": "as intended", "2": "swapped", "3": "not bounded"}
    assert digest_.n_robots == 3


def test_a_job_report_says_what_ran_and_how_long(tmp_path_factory, tmp_path):
    db = copy_store(chosen_store(tmp_path_factory), tmp_path)
    job = job_preset("tiny").to_dict()
    text = _report(db, tmp_path / "job", job=job, elapsed_s=12.4)
    summary = _summary(text)
    settings = text.split('<h2 id="settings">')[1]
    assert "morphevo steering study: job &#x27;tiny&#x27;" in text
    assert "this run of the job took 12 s before this report" in summary and "Job settings" in settings
    assert "<td>steering duration</td><td>10.4 s per run</td>" in settings
    assert '<td>steering replicates</td><td class="num">4</td>' in settings
    assert '<td>calibration held_out_replicates</td><td class="num">2</td>' in settings
    physics = f'<a href="#term-physics-{slug(job["physics"])}">{job["physics"]}</a>'
    assert f"<td>physics (every evolution, steering and calibration run)</td><td>{physics}</td>" in settings
    assert "each experiment&#x27;s own" not in text
    check_html(text)
    check_said_once(text)


def test_parts_not_run_yet_are_named_not_failed(tmp_path_factory, tmp_path):
    evolved = copy_store(tiny_store(tmp_path_factory), tmp_path, "evolved.db")
    text = _report(evolved, tmp_path / "evolved")
    assert "No agents chosen yet: run `morphevo select --experiment study`" in text and "Fig. 5" in text
    assert "No experiment has steering runs to show yet." in _summary(text)
    check_html(text)
    check_said_once(text)
    chosen = copy_store(chosen_store(tmp_path_factory), tmp_path, "chosen.db")
    text = _report(chosen, tmp_path / "chosen", experiments=[EXPERIMENT])
    assert "Steering has not run yet: run `morphevo steer --experiment study`" in text and "Figs. 8-9" in text
    assert "not steered yet" in text
    # Gains without a zero gain (steer always runs one: its runs deleted): the runs are listed, the
    # analysis says why it is missing.
    store = open_store(chosen, create=False)
    try:
        run_steering(store, EXPERIMENT, (0.0, 0.05), duration=0.2)
        with store.session() as session, session.begin():
            session.execute(delete(SteeringRun).where(SteeringRun.gain == 0))
    finally:
        store.close()
    text = _report(chosen, tmp_path / "one-gain", experiments=["1"])
    assert "No analysis of these runs:" in text and "need a zero gain" in text and "Table I" not in text
    row = _row(text, "study", SETUP.replace("1 s per run", "0.2 s per run"))
    # no analysis; one run per gain: no verdict over replicates
    assert _cells(row)[-6:] == ["n/a"] * 3 + ["-"] * 3
    assert sorted(p.stem for p in (tmp_path / "one-gain").rglob("*.png")) == ["chosen-bodies", "fitness"]
    check_html(text)


def test_bad_input_writes_nothing(tmp_path_factory, tmp_path, capsys):
    db = copy_store(tiny_store(tmp_path_factory), tmp_path)
    out = tmp_path / "out"
    assert main(["report", "--db", str(db), "--out", str(out), "--experiment", "nope"]) == 2
    assert "no experiment 'nope' in the store" in capsys.readouterr().err and not out.exists()
    out.write_text("a file")
    assert main(["report", "--db", str(db), "--out", str(out)]) == 2
    assert "exists and is not a folder" in capsys.readouterr().err
    assert main(["report", "--db", str(tmp_path / "missing.db"), "--out", str(tmp_path / "r")]) == 2
    assert "no database at" in capsys.readouterr().err
