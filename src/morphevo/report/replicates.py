"""The report's parts for a steering setup with replicates: the statistical verdict and dose-response.

``significance_section`` judges a replicated trajectory folder with ``analysis.significance`` (the course
turning rate, Welch per gain, Holm across robots, minimum effect) and tabulates per robot its verdict,
its p before and after Holm's correction and every steered gain's effect with its interval;
``dose_section`` draws ``analysis.dose``'s figure (effect and displacement kept against the gain) of a
folder, possibly one with more gains than the verdict's (e.g. a calibration's magnitudes at hinge 0).
Both say, in their text, what was measured and tested, at which alpha and minimum effect.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

from morphevo.analysis.dose import dose_response, plot_dose_response
from morphevo.analysis.significance import (
    ALPHA,
    MIN_EFFECT,
    GainEffect,
    SteeringVerdict,
    steering_significance,
)
from morphevo.analysis.trajectories import SteeringData
from morphevo.errors import MorphevoError
from morphevo.report.html import Figure, Section, Table
from morphevo.report.terms import STATISTICAL, verdict_definitions
from morphevo.sim.course import COURSE_WINDOW_S

#: The measure, the test and the levels of the statistical verdict, in words.
METHOD = (
    "Measure: the course turning rate (deg/s, left = counter-clockwise positive), the mean change per "
    f"second of the direction of {COURSE_WINDOW_S:g}-s chords of the path, which does not depend on where "
    "the robot happens to go (docs/steering-analysis.md). Effect of a gain: the mean rate of its "
    "replicates minus that of the zero-gain replicates, with Welch's 95% interval. Test: Welch's two-sided "
    "t-test per steered gain; a robot's p is the largest of its gains' (every gain must have an effect), "
    f"Holm-corrected across the robots judged together; alpha = {ALPHA:g}; minimum effect {MIN_EFFECT:g} "
    "deg/s (a course turned 30 degrees further in 30 s)."
)


def effect_cell(effect: GainEffect) -> str:
    """``+2.31 [+0.52, +4.10]``: an effect (deg/s) and its interval."""
    return f"{effect.effect:+.2f} [{effect.low:+.2f}, {effect.high:+.2f}]"


def significance_section(data: SteeringData) -> tuple[Section, dict[str, int]]:
    """The statistical verdict of a replicated folder per robot, and its counts (word -> count; empty
    when the folder cannot be judged, the section then says why)."""
    section = Section("verdicts over replicates", level=3)
    try:
        results = steering_significance(data)
    except MorphevoError as exc:
        section.paragraphs.append(f"No statistical verdict for these runs: {exc}.")
        return section, {}
    steered = [g for g in data.gains if g != 0]
    header = ["robot", "verdict", "p (largest of its gains)", "p, Holm-corrected"]
    for gain in steered:
        header += [f"gain {gain:g}: effect (deg/s) [95% CI]", f"gain {gain:g}: p"]
    rows = []
    for result in results:
        row: list[object] = [result.robot_id, str(result.verdict), result.p, result.p_adjusted]
        for effect in result.effects:
            row += [effect_cell(effect), effect.p]
        rows.append(row)
    found = Counter(str(r.verdict) for r in results)
    counts = {str(word): found[str(word)] for word in SteeringVerdict}
    shown = ", ".join(f"{n} {word}" for word, n in counts.items())
    section.paragraphs += [
        f"Every robot's {data.replicates} replicates per gain (replicate 0 the paper's unperturbed run, "
        "replicates 1 and up started from a CPG state moved by 1e-3 of the amplitude, "
        f"docs/steering-study.md) judged together, {len(results)} robots. {METHOD} Counts: {shown}. The "
        "verdict words:",
    ]
    section.definitions = verdict_definitions((str(w) for w in SteeringVerdict), STATISTICAL)
    section.tables.append(
        Table(
            header,
            rows,
            "Per robot: the statistical verdict, its p (uncorrected, then Holm-corrected across the "
            f"{len(results)} robots) and each steered gain's effect on the course turning rate with its "
            "95% interval and uncorrected p.",
        )
    )
    return section, counts


def dose_section(data: SteeringData, path: Path, note: str = "") -> Section:
    """The dose-response figure of a replicated folder (PNG at ``path``); ``note`` says where its runs
    come from when that is not the verdict's folder."""
    section = Section("dose-response and the displacement kept", level=3)
    try:
        results = dose_response(data)
    except MorphevoError as exc:
        section.paragraphs.append(f"No dose-response for these runs: {exc}.")
        return section
    plot_dose_response(results, path).clear()
    gains = ", ".join(f"{g:g}" for g in data.gains)
    section.paragraphs.append(
        f"Gains {gains}, {data.replicates} replicates each, {len(results)} robots. {note}".strip()
    )
    caption = (
        "Dose-response. Left: per robot (one colour and marker each, set side by side at each gain) the "
        "effect of the gain on the course turning rate (deg/s, left positive: mean over the replicates at "
        "the gain minus at gain 0) with its Welch 95% interval; grey band: |effect| below the minimum "
        f"effect, {MIN_EFFECT:g} deg/s. Right: the displacement kept, mean fitness (paper Eq. 4) at the "
        "gain over mean fitness at gain 0 (1: as far as without input; a calibration refuses a gain that "
        "keeps less than 0.5), with a delta-method 95% interval."
    )
    section.figures.append(Figure(path, caption))
    return section
