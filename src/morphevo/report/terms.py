"""The words of the report, defined once: verdicts, criteria, settings with their units, physics.

Every verdict word the report prints is defined here and shown beside the table that uses it. Verdicts
come in families, each with its own words (``VERDICT_MEANINGS``: family -> word -> meaning): the
single-run verdicts of ``analysis.verdicts`` (the paper's protocol, one run per gain), the statistical
verdict over replicates of ``analysis.significance``, and the held-out verdict of a calibration
(``steering.calibrate``). A word two families share ("as intended") is defined by each in its own terms.
The single-run family names its criteria in ``CRITERION_MEANINGS``; the ``PRIMARY_CRITERION`` is the
one the summary counts.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from morphevo.analysis.significance import ALPHA, MIN_EFFECT, SteeringVerdict
from morphevo.analysis.verdicts import COURSE_WINDOW_S, Verdict
from morphevo.errors import MorphevoError
from morphevo.physics import CONTROL_RATE, physics_settings
from morphevo.report.figures import MIN_ROBOTS_FOR_INTERVAL, two_robot_share
from morphevo.steering.calibrate import MIN_KEPT, PAPER_GAIN, PAPER_HINGE
from morphevo.steering.steer import SteeringSetup

#: The verdict families, by what they judge.
SINGLE_RUN = "one run per gain"
STATISTICAL = "over replicates"
HELD_OUT = "held out"
#: A held-out verdict where a run of the agent failed.
FAILED = "failed"
_SIGNIFICANT = (
    f"significantly (Welch's test against the zero-gain replicates, the agent's largest p Holm-corrected "
    f"across the agents judged together, below alpha = {ALPHA:g}) and by at least the minimum effect of "
    f"{MIN_EFFECT:g} deg/s"
)
#: What each verdict word of each family means.
VERDICT_MEANINGS: dict[str, dict[str, str]] = {
    SINGLE_RUN: {
        Verdict.AS_INTENDED: "every positive gain ended left of the zero-gain run (deviation > 0) and every "
        "negative gain right of it (< 0): the zero-gain path lies between them, positive input steering "
        "left, as the paper intends",
        Verdict.SWAPPED: "the reverse: every positive gain ended right and every negative gain left; the "
        "zero-gain path lies between them, but the sides are exchanged",
        Verdict.NOT_BOUNDED: "neither pattern holds for every steered run (e.g. both signs of gain end on "
        "the same side), or a deviation is 0 or undefined (a zero-gain run that ends where it started)",
    },
    STATISTICAL: {
        SteeringVerdict.AS_INTENDED: "every positive gain turned the course left (an effect on the course "
        f"turning rate > 0) and every negative gain right, each {_SIGNIFICANT}: the input steers, as the "
        "paper intends",
        SteeringVerdict.SWAPPED: f"every steered gain changed the course {_SIGNIFICANT}, but with the sides "
        "exchanged: positive gains turned right, negative gains left",
        SteeringVerdict.NO_EFFECT: "not every steered gain changed the course significantly and by the "
        "minimum effect, or gains of opposite sign turned it to the same side: these runs show no steering "
        "(it may exist below what they can detect)",
    },
    HELD_OUT: {
        SteeringVerdict.AS_INTENDED: "on the held-out replicates (other seeds than those the choice was "
        f"made on) the protocol's left gain (the paper's: +{PAPER_GAIN:g} into hinge {PAPER_HINGE}; the "
        "calibrated: its gain g into its hinge) turned the course left and the opposite gain right, each "
        f"{_SIGNIFICANT}",
        SteeringVerdict.SWAPPED: "the same, significant and large enough, but the left gain turned the "
        "course right and the opposite gain left",
        SteeringVerdict.NO_EFFECT: "otherwise: no steering shown on the held-out replicates",
        FAILED: "a held-out run of the agent failed (e.g. its CPG blew up): counted as not as intended",
    },
}
#: What a calibration's choice needs to qualify (docs/steering-study.md, calibrate).
QUALIFIED_MEANING = (
    "on the calibration replicates, both signs of the gain changed the course turning rate significantly "
    f"(Welch, p < {ALPHA:g} each, not corrected: the held-out test is the one that counts), in opposite "
    f"directions, each by at least {MIN_EFFECT:g} deg/s, and both kept at least {MIN_KEPT:.0%} of the "
    "zero-gain displacement; the largest smaller effect of the two signs wins. Not qualified: no "
    f"candidate did, and the choice is the paper's protocol (hinge {PAPER_HINGE}, +{PAPER_GAIN:g})"
)
#: The criterion the summary counts: the paper's (which side of the zero-gain path a run ends on).
PRIMARY_CRITERION = "lateral"
#: What each criterion measures, with its unit.
CRITERION_MEANINGS: dict[str, str] = {
    "lateral": "signed distance (m) of a steered run's final position from the zero-gain run's line of "
    "travel (the line from its first to its last position), left positive; primary: the paper's "
    "criterion, a position sums the whole run",
    "heading": "final true heading (yaw of the core) minus the zero-gain run's, degrees in (-180, 180], "
    "counter-clockwise (left) positive; secondary: it depends on the gait's phase at the last sample",
    "course": f"direction of travel over the last {COURSE_WINDOW_S:g} s minus the zero-gain run's, degrees, "
    "left positive; secondary (a heading from x, y alone)",
}
#: Labels and units of the evolution settings the store records (others are shown by their key).
SETTING_LABELS: dict[str, tuple[str, str]] = {
    "population_size": ("population size μ", ""),
    "offspring_size": ("offspring per generation λ", ""),
    "generations": ("generations after the initial one", ""),
    "repetitions": ("repetitions (independent evolutions)", ""),
    "tournament_size": ("tournament size", ""),
    "crossover_probability": ("crossover probability", ""),
    "mutation_probability": ("mutation probability", ""),
    "elitism": ("elitism (the fittest always survives)", ""),
    "physics": ("physics", ""),
    "duration": ("evaluation duration (simulated)", "s"),
    "dynamics": ("CPG dynamics", ""),
}


def verdict_definitions(
    words: Iterable[str], family: str = SINGLE_RUN, labelled: bool = False
) -> list[tuple[str, str]]:
    """(word, meaning) for each verdict word of ``family``, in the order given (``labelled``: the
    family named after the word, where several families meet); unknown words raise."""
    meanings = VERDICT_MEANINGS[family]
    label = f" ({family})" if labelled else ""
    try:
        return [(f"“{word}”{label}", meanings[word]) for word in words]
    except KeyError as exc:
        raise MorphevoError(f"the report has no definition of the verdict {exc} ({family})") from None


def criterion_definitions(criteria: Iterable[str]) -> list[tuple[str, str]]:
    """(criterion, meaning) for each criterion, the primary one marked."""
    return [(f"{c} (primary)" if c == PRIMARY_CRITERION else c, CRITERION_MEANINGS[c]) for c in criteria]


def describe_physics(name: str) -> str:
    """A physics preset as ``morphevo presets`` names it, with what it is: integrator, timestep (ms)."""
    try:
        settings = physics_settings(name)
    except MorphevoError:
        return f"{name} (not a preset of this version)"
    timestep = f"timestep {settings.timestep * 1e3:g} ms"
    return f"{name} ({settings.integrator}, {timestep}, control {CONTROL_RATE:g} Hz)"


def describe_setup(setup: SteeringSetup) -> str:
    """A steering setup in words, with units (the physics by name: ``describe_physics`` says more)."""
    return (
        f"input hinge {setup.input_hinge}, dynamics {setup.dynamics}, physics {setup.physics}, "
        f"{setup.duration:g} s per run"
    )


def setting_rows(settings: Mapping[str, Any]) -> list[list[str]]:
    """The evolution settings as (setting, value) rows with units; the evaluations they make added."""
    rows = []
    for key, value in settings.items():
        label, unit = SETTING_LABELS.get(key, (key, ""))
        if key == "physics":
            shown = describe_physics(str(value))
        elif isinstance(value, bool):
            shown = "on" if value else "off"
        else:
            shown = f"{value:g}" if isinstance(value, float) else str(value)
        rows.append([label, f"{shown} {unit}".strip()])
    if "dynamics" not in settings:
        rows.append(
            [
                "CPG dynamics",
                "continuous (not recorded: experiments stored before the setting existed ran it)",
            ]
        )
    try:
        per_repetition = settings["population_size"] + settings["generations"] * settings["offspring_size"]
        rows.append(["evaluations", f"{settings['repetitions'] * per_repetition}"])
    except (KeyError, TypeError):
        pass
    return rows


def interval_note(n_robots: int) -> str:
    """Why a bootstrap interval over ``n_robots`` robots is uninformative (empty when it is not)."""
    if n_robots >= MIN_ROBOTS_FOR_INTERVAL:
        return ""
    return (
        f"The intervals rest on {n_robots} robots and are uninformative (fewer than "
        f"{MIN_ROBOTS_FOR_INTERVAL}): a bootstrap resample that holds only two distinct robots has r = ±1 "
        f"exactly, and with {n_robots} robots {two_robot_share(n_robots):.0%} of the resamples do, so at "
        "least one end of a 95% interval is ±1 whatever the data (at 6 robots it is 2%)."
    )
