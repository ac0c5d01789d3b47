"""The words of the report, defined once: verdicts, criteria, settings with their units, physics.

Every verdict word the report prints is defined here and shown beside the table that uses it. A verdict
family (the single-run verdicts of ``study.verdicts``; later ones, e.g. a statistical verdict over
replicates, add theirs to ``VERDICT_MEANINGS``) names its criteria in ``CRITERION_MEANINGS``; the
``PRIMARY_CRITERION`` is the one the summary counts.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from morphevo.errors import MorphevoError
from morphevo.physics import CONTROL_RATE, physics_settings
from morphevo.study.figures import MIN_ROBOTS_FOR_INTERVAL, two_robot_share
from morphevo.study.steer import SteeringSetup
from morphevo.study.verdicts import COURSE_WINDOW_S, Verdict

#: What each verdict word means (the single-run verdicts: one run per gain, paper section IV-A).
VERDICT_MEANINGS: dict[str, str] = {
    Verdict.AS_INTENDED: "every positive gain ended left of the zero-gain run (deviation > 0) and every "
    "negative gain right of it (< 0): the zero-gain path lies between them, positive input steering left, "
    "as the paper intends",
    Verdict.SWAPPED: "the reverse: every positive gain ended right and every negative gain left; the zero-"
    "gain path lies between them, but the sides are exchanged",
    Verdict.NOT_BOUNDED: "neither pattern holds for every steered run (e.g. both signs of gain end on the "
    "same side), or a deviation is 0 or undefined (a zero-gain run that ends where it started)",
}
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


def verdict_definitions(words: Iterable[str]) -> list[tuple[str, str]]:
    """(word, meaning) for each verdict word, in the order given; unknown words raise."""
    try:
        return [(f"“{word}”", VERDICT_MEANINGS[word]) for word in words]
    except KeyError as exc:
        raise MorphevoError(f"the report has no definition of the verdict {exc}") from None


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
