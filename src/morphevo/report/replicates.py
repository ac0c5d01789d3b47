"""The report's parts for a steering setup with replicates: the statistical verdict and dose-response.

``significance_section`` judges a replicated trajectory folder with ``analysis.significance`` (the course
turning rate, Welch per gain, Holm across robots, minimum effect) and tabulates per robot its verdict,
its p before and after Holm's correction, its command verdict (``analysis.commands``: a gain that turns
it left and one that turns it right) and every steered gain's effect with its interval;
``dose_section`` draws ``analysis.dose``'s figure (effect and displacement kept against the gain) of a
folder, possibly one with more gains than the verdict's (e.g. a calibration's magnitudes at hinge 0).
What the measure, the test and the levels are is the glossary's (``report.terms``); the parts link to it.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

from morphevo.analysis.commands import RobotCommands, command_verdicts
from morphevo.analysis.dose import dose_response, plot_dose_response
from morphevo.analysis.significance import MIN_EFFECT, GainEffect, steering_significance
from morphevo.analysis.trajectories import SteeringData
from morphevo.errors import MorphevoError
from morphevo.report.html import Figure, Section, Table, term
from morphevo.report.terms import COMMANDS, STATISTICAL, family, verdict


def effect_cell(effect: GainEffect) -> str:
    """``+2.31 [+0.52, +4.10]``: an effect (deg/s) and its interval."""
    return f"{effect.effect:+.2f} [{effect.low:+.2f}, {effect.high:+.2f}]"


def significance_section(
    data: SteeringData, label: str = "this setup"
) -> tuple[Section, dict[str, str], dict[str, str]]:
    """The statistical verdict of a replicated folder per robot (its captions naming it ``label``), and
    each robot's verdict word and command verdict word (both empty when the folder cannot be judged, the
    section then says why)."""
    section = Section("verdicts over replicates", level=3)
    try:
        results = steering_significance(data)
        commands = {r.robot_id: r for r in command_verdicts(data)}
    except MorphevoError as exc:
        section.paragraphs.append(f"No statistical verdict for these runs: {exc}.")
        return section, {}, {}
    steered = [g for g in data.gains if g != 0]
    header = ["robot", "verdict", "p (largest of its gains)", "p, Holm-corrected"]
    header += [family(COMMANDS, "command verdict"), "commands turning it left, right"]
    for gain in steered:
        header += [f"gain {gain:g}: {term('effect', 'effect')} (deg/s) [95% CI]", f"gain {gain:g}: p"]
    rows = []
    for result in results:
        row: list[object] = [
            result.robot_id,
            verdict(str(result.verdict), STATISTICAL),
            result.p,
            result.p_adjusted,
            verdict(str(commands[result.robot_id].verdict), COMMANDS),
            _sides(commands[result.robot_id]),
        ]
        for effect in result.effects:
            row += [effect_cell(effect), effect.p]
        rows.append(row)
    section.paragraphs.append(
        f"{len(results)} robots judged together ({term('significant', 'the test')}), "
        f"{data.replicates} {term('replicate', 'replicates')} per gain."
    )
    section.tables.append(
        Table(
            header,
            rows,
            f"Per robot of {label}: the {family(STATISTICAL, 'verdict over replicates')}, its p and each "
            "steered gain's effect with its own p.",
            kind="the verdicts over replicates",
            reading=f"p: uncorrected (the largest of the robot's gains), then Holm-corrected across the "
            "robots judged together; the command verdict of the same runs, with the gains that turn the "
            f"robot left and right; effects on the {term('course-turning-rate', 'course turning rate')} "
            "with Welch's 95% interval, and each gain's uncorrected p.",
        )
    )
    words = {r.robot_id: str(r.verdict) for r in results}
    return section, words, {robot: str(r.verdict) for robot, r in commands.items()}


def _sides(result: RobotCommands) -> str:
    """``+0.05, 0``: the gains that turn a robot left and right ("none" for a side none turns)."""
    return ", ".join("none" if g is None else f"{g:+g}" if g else "0" for g in (result.left, result.right))


def verdict_counts(by_robot: dict[str, str], words: list[str]) -> dict[str, int]:
    """Word -> how many robots have it, for every word."""
    found = Counter(by_robot.values())
    return {word: found[word] for word in words}


def dose_section(data: SteeringData, path: Path, note: str = "", label: str = "this setup") -> Section:
    """The dose-response figure of a replicated folder (PNG at ``path``, its caption naming it ``label``);
    ``note`` says where its runs come from when that is not the verdict's folder."""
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
    reading = (
        "Left: per robot (one colour and marker each, set side by side at each gain) the "
        f"{term('effect', 'effect')} of the gain with its Welch 95% interval; grey band: |effect| below the "
        f"minimum effect, {MIN_EFFECT:g} deg/s. Right: the {term('displacement-kept', 'displacement kept')} "
        "with its 95% interval."
    )
    section.figures.append(
        Figure(path, f"Dose-response of {label}.", kind="the dose-response figure", reading=reading)
    )
    return section
