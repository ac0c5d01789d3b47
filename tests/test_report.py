"""The study's HTML report, from real stores, checked in headless Chromium; and its partial states."""

from __future__ import annotations

from morphevo.cli import main
from morphevo.store.db import open_store
from morphevo.study.choose import chosen_agents
from morphevo.study.report import write_report
from morphevo.study.steer import run_steering
from tests.browser import check_page
from tests.conftest import EXPERIMENT, GAINS, chosen_store, copy_store, digest, steered_store, tiny_store

PARTS = ("settings", "Fig. 5", "Figs. 8-9", "Fig. 6", "Figs. 10, 12", "Figs. 11, 13", "Table I", "verdicts")
FIGURES = ("fitness", "chosen-bodies", "sensory-input", "paths", "correlations", "cascade")


def _report(db, out, **options):
    store = open_store(db, create=False)
    try:
        return write_report(store, out, **options).read_text(encoding="utf-8")
    finally:
        store.close()


def test_the_report_shows_every_part_and_renders(tmp_path_factory, tmp_path, capsys):
    db = copy_store(steered_store(tmp_path_factory), tmp_path)
    before = digest(db)
    out = tmp_path / "report"
    assert main(["report", "--db", str(db), "--out", str(out), "--quiet"]) == 0
    page = out / "report.html"
    assert capsys.readouterr().out.strip() == f"wrote {page}"
    assert digest(db) == before  # the report only reads the store
    text = page.read_text(encoding="utf-8")
    assert all(part in text for part in PARTS)
    assert "robots used (dropped)" in text and "bootstrap interval" in text
    assert "input hinge 0, physics &#x27;paper&#x27;, 1 s" in text
    assert 'src="file' not in text and "http" not in text.split("<body>")[1]
    folder = out / EXPERIMENT
    assert sorted(p.stem for p in folder.rglob("*.png")) == sorted(FIGURES)
    store = open_store(db, create=False)
    with store.session() as session:
        robots = [str(agent.individual_id) for agent in chosen_agents(session, 1)]
    store.close()
    assert all(f"individual {robot}" in text for robot in robots)
    (trajectories,) = folder.glob("steering-*/trajectories")
    assert len(list(trajectories.iterdir())) == len(robots) * len(GAINS)
    check = check_page(page, height=3000)
    assert check.console_errors == []
    assert check.images_total == len(FIGURES) and check.images_loaded == check.images_total
    dark = (check.screenshot[..., :3] < 0.9).any(axis=-1)
    assert dark.mean() > 0.02  # not blank: text and figures cover the page


def test_parts_not_run_yet_are_named_not_failed(tmp_path_factory, tmp_path):
    evolved = copy_store(tiny_store(tmp_path_factory), tmp_path, "evolved.db")
    text = _report(evolved, tmp_path / "evolved")
    assert "No agents chosen yet: run `morphevo select --experiment study`" in text and "Fig. 5" in text
    chosen = copy_store(chosen_store(tmp_path_factory), tmp_path, "chosen.db")
    text = _report(chosen, tmp_path / "chosen", experiments=[EXPERIMENT])
    assert "Steering has not run yet: run `morphevo steer --experiment study`" in text and "Figs. 8-9" in text
    # Gains without a zero gain: the runs are listed, the analysis says why it is missing.
    store = open_store(chosen, create=False)
    try:
        run_steering(store, EXPERIMENT, (0.05,), duration=0.2)
    finally:
        store.close()
    text = _report(chosen, tmp_path / "one-gain", experiments=["1"])
    assert "No analysis of these runs:" in text and "need a zero gain" in text and "Table I" not in text
    assert sorted(p.stem for p in (tmp_path / "one-gain").rglob("*.png")) == ["chosen-bodies", "fitness"]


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
