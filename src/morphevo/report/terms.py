"""The words of the report, each defined once: its glossary, and the links that use it.

``GLOSSARY`` holds every term the report can use, in the order the glossary lists them; the page shows
those it links to (``html.glossary``), so a word is defined at the end of the page, once, and every use
is a link (``html.term``). Verdicts come in families, each with its own words (``VERDICT_MEANINGS``:
family -> word -> meaning): the single-run verdicts of ``analysis.verdicts`` (the paper's protocol, one
run per gain), the statistical verdict over replicates of ``analysis.significance``, the command verdict
over the same replicates of ``analysis.commands``, and the held-out verdict of a calibration
(``steering.calibrate``); a word two families share ("as intended") has an entry in each. The single-run
family's criteria are ``CRITERION_MEANINGS``; the ``PRIMARY_CRITERION`` is the one the summary counts. A
physics preset is a term of its own (``physics_definitions``).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from morphevo.analysis.commands import CommandVerdict
from morphevo.analysis.significance import ALPHA, MIN_EFFECT, SteeringVerdict
from morphevo.analysis.verdicts import COURSE_WINDOW_S, Verdict
from morphevo.errors import MorphevoError
from morphevo.goto.evaluate import GOAL_DIRECTIONS
from morphevo.physics import CONTROL_RATE, physics_settings
from morphevo.report.figures import MIN_ROBOTS_FOR_INTERVAL, two_robot_share
from morphevo.report.html import Definition, slug, term
from morphevo.steering.calibrate import MIN_KEPT, PAPER_GAIN, PAPER_HINGE
from morphevo.steering.steer import SteeringSetup, describe_input

#: The verdict families, by what they judge.
SINGLE_RUN = "one run per gain"
STATISTICAL = "over replicates"
HELD_OUT = "held out"
COMMANDS = "by command"
#: A held-out verdict where a run of the agent failed.
FAILED = "failed"
#: The glossary key of each family (its words' keys start with it).
FAMILY_KEYS = {
    SINGLE_RUN: "single-run",
    STATISTICAL: "statistical",
    COMMANDS: "command-verdict",
    HELD_OUT: "held-out-verdict",
}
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
        SteeringVerdict.AS_INTENDED: "every positive gain turned the course left (an "
        f"{term('effect', 'effect')} > 0) and every negative gain right, each "
        f"{term('significant', 'significantly')}: the input steers, as the paper intends",
        SteeringVerdict.SWAPPED: "every steered gain changed the course "
        f"{term('significant', 'significantly')}, but with the sides exchanged: positive gains turned "
        "right, negative gains left",
        SteeringVerdict.NO_EFFECT: "not every steered gain changed the course significantly, or gains of "
        "opposite sign turned it to the same side: these runs show no steering (it may exist below what "
        "they can detect)",
    },
    COMMANDS: {
        CommandVerdict.BOTH_WAYS: "some gain turned the course left and some gain right (gain 0 counts as "
        f"one), each by at least the minimum effect and {term('significant', 'significantly')}: a "
        "feedback that chooses among the commands has one for each side",
        CommandVerdict.ONE_WAY: "a gain turned the course significantly to one side, none to the other "
        "(not corrected across the robots)",
        CommandVerdict.NO_TURN: "no gain turned the course significantly by the minimum effect",
    },
    HELD_OUT: {
        SteeringVerdict.AS_INTENDED: f"on the {term('held-out', 'held-out replicates')} the protocol's left "
        f"gain (the {term('paper-protocol', 'paper')}'s or the calibrated g into its hinge) turned the "
        f"course left and the opposite gain right, each {term('significant', 'significantly')}",
        SteeringVerdict.SWAPPED: "the same, significantly, but the left gain turned the course right and "
        "the opposite gain left",
        SteeringVerdict.NO_EFFECT: "otherwise: no steering shown on the held-out replicates",
        FAILED: "a held-out run of the agent failed (e.g. its CPG blew up): counted as not as intended",
    },
}
#: The family entries: what a verdict of the family judges.
FAMILY_MEANINGS = {
    SINGLE_RUN: "the paper's protocol: one run per gain (replicate 0), judged by the side of the zero-gain "
    "run each steered run ends on, by a criterion. Such a verdict is the sign of a single draw: the gaits "
    "are chaotic (moving the core 1e-9 m at the start changes a 30-s fitness by 5.5 % in the median, "
    "docs/physics.md), so these words alone do not show that the input steers; with no effect at all, two "
    "independent fair signs give “as intended” and “swapped” a quarter of the time each",
    STATISTICAL: f"the verdict on every {term('replicate', 'replicate')} of every gain, by the "
    f"{term('course-turning-rate', 'course turning rate')}: is each steered gain's "
    f"{term('effect', 'effect')} {term('significant', 'significant')}, and on the intended side?",
    COMMANDS: "beyond the paper: every gain, 0 included, as a command of a feedback that measures what "
    "each does (docs/steering-analysis.md, the command verdict): does one command turn the course left "
    "and another right, whichever gain 0 does? Student's one-sample t of each command's mean "
    f"{term('course-turning-rate', 'course turning rate')}, Bonferroni over the commands, the weaker "
    "side's p Holm-corrected across the robots",
    HELD_OUT: f"a {term('calibration', 'calibration')}'s verdict on the "
    f"{term('held-out', 'held-out replicates')}, of the paper's protocol and of the calibrated choice",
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


def _family(name: str, title: str) -> list[Definition]:
    """A verdict family's entry (``title``) and one per word, each word labelled with the family."""
    key = FAMILY_KEYS[name]
    words = [Definition(f"{key}-{slug(w)}", f"{w} ({name})", m) for w, m in VERDICT_MEANINGS[name].items()]
    return [Definition(key, title, FAMILY_MEANINGS[name]), *words]


_SHARES = ", ".join(f"{two_robot_share(n):.0%} at {n}" for n in range(3, MIN_ROBOTS_FOR_INTERVAL + 1))
#: Every term, in the glossary's order: the runs, the single-run verdict, the statistical verdict,
#: dose-response, calibration, Table I, goto.
GLOSSARY: tuple[Definition, ...] = (
    Definition(
        "fitness",
        "fitness",
        "the xy displacement (m) of the core from the start to the end of a run (paper Eq. 4)",
    ),
    Definition(
        "diversity",
        "diversity",
        "an agent's mean Euclidean distance from its measure vector to the other candidates'; the chosen "
        "agents are the most diverse of the final generation of every repetition, each kept unless it lies "
        "too close to one kept before it (docs/steering-study.md, select)",
    ),
    Definition(
        "sensory-input",
        "s (sensory input)",
        "s = atan2(Fy, Fx) (Fx + Fy) × gain (paper Eq. 3; F: the core IMU's specific force in m/s²), "
        "entering the oscillator of the input hinge through Eq. 2; at gain 0 it is 0 throughout",
    ),
    Definition(
        "replicate",
        "replicate",
        "replicate 0 is the paper's unperturbed run; replicate k ≥ 1 starts from a CPG state moved by 1e-3 "
        "of the amplitude, seeded per agent and replicate and the same at every gain "
        "(docs/steering-study.md)",
    ),
    Definition(
        "gain-styles",
        "gains as drawn",
        "negative gains vermillion dashed, zero black solid, positive blue dash-dotted; several gains of one "
        "sign fade with smaller magnitude (Okabe and Ito's palette, told apart with every common "
        "colour-vision deficiency)",
    ),
    Definition(
        "theta",
        "θ",
        "atan2(y, x), the polar angle (deg) of the core's position: where it is, not its heading",
    ),
    *_family(SINGLE_RUN, "verdict, one run per gain"),
    Definition(
        "deviation",
        "deviation",
        "a steered run's difference from the zero-gain run of the same robot, by a criterion",
    ),
    *(Definition(f"criterion-{c}", f"{c} (criterion)", m) for c, m in CRITERION_MEANINGS.items()),
    *_family(STATISTICAL, "verdict over replicates"),
    Definition(
        "course-turning-rate",
        "course turning rate",
        f"the mean change per second of the direction of {COURSE_WINDOW_S:g}-s chords of the path (deg/s, "
        "left = counter-clockwise positive); it does not depend on where the robot happens to go "
        "(docs/steering-analysis.md)",
    ),
    Definition(
        "effect",
        "effect",
        "of a gain: the mean course turning rate of its replicates minus that of the zero-gain replicates "
        "(deg/s, left positive), with Welch's 95% interval",
    ),
    Definition(
        "significant",
        "significant",
        "Welch's two-sided t-test of a steered gain's replicates against the zero-gain replicates; a "
        "robot's p is the largest of its gains' (every gain must have an effect), Holm-corrected across the "
        f"robots judged together. Significant: below alpha = {ALPHA:g}, with an effect of at least the "
        f"minimum, {MIN_EFFECT:g} deg/s (a course turned 30 degrees further in 30 s)",
    ),
    *_family(COMMANDS, "command verdict"),
    Definition(
        "displacement-kept",
        "displacement kept",
        "mean fitness at a gain over mean fitness at gain 0 (1: as far as without input), with a "
        f"delta-method 95% interval; a calibration refuses a gain that keeps less than {MIN_KEPT:g}",
    ),
    Definition(
        "calibration",
        "calibration",
        "beyond the paper: per agent, every hinge as the input and both signs of each gain magnitude on the "
        f"calibration replicates; the choice is the {term('qualified', 'qualified')} candidate that steers "
        "most. The choice (its gain g, turning left, and -g) and the paper's protocol are then judged on the "
        f"{term('held-out', 'held-out replicates')}. Candidates at other hinges have no zero-gain runs of "
        "their own: at gain 0 the input hinge makes no difference, so they are compared with those of hinge "
        "0 (docs/steering-study.md, calibrate)",
    ),
    Definition(
        "paper-protocol",
        "the paper's protocol",
        f"s into hinge {PAPER_HINGE} with the gains +{PAPER_GAIN:g} (to turn left) and -{PAPER_GAIN:g}",
    ),
    Definition(
        "held-out",
        "held-out replicates",
        "replicates the calibration's choice was not made on (other seeds): both protocols are judged on "
        "them, each Holm-corrected across the agents of the calibration",
    ),
    Definition(
        "qualified",
        "qualified",
        "on the calibration replicates, both signs of the gain changed the course turning rate significantly "
        f"(Welch, p < {ALPHA:g} each, not corrected: the held-out test is the one that counts), in opposite "
        f"directions, each by at least {MIN_EFFECT:g} deg/s, and both kept at least {MIN_KEPT:.0%} of the "
        "zero-gain displacement; the largest smaller effect of the two signs wins. Not qualified: no "
        f"candidate did, and the choice is the paper's protocol (hinge {PAPER_HINGE}, +{PAPER_GAIN:g})",
    ),
    *_family(HELD_OUT, "held-out verdict"),
    Definition(
        "table-i",
        "Table I (correlation cascade)",
        "Pearson r (dimensionless, -1 to 1) across robots of each morphological measure with each robot's "
        "own r of the gain with a final value, with a bootstrap 95% interval over the robots. A strong r "
        "says that robots with more of a measure respond differently to the gain; it rests on as many "
        "points as there are robots",
    ),
    Definition(
        "three-points",
        "r on 3 points",
        "with 3 gains a robot's r rests on 3 points: with no effect at all (normal scatter) |r| > 0.9 occurs "
        "for 29% of robots (the exact distribution of r for 3 points), so a single bar says little",
    ),
    Definition(
        "table-i-na",
        "n/a (Table I)",
        "undefined: fewer than 2 robots have a defined r(gain, value) (a robot whose final value is the same "
        "at every gain has none: it is dropped), the measure is constant over the robots used, or their r "
        "are all equal; Pearson r needs variation in both",
    ),
    Definition(
        "uninformative",
        "uninformative interval (†)",
        f"a bootstrap interval over fewer than {MIN_ROBOTS_FOR_INTERVAL} robots: a resample that holds only "
        f"two distinct robots has r = ±1 exactly, and with n robots C(n, 2) (2^n - 2) / n^n of them do "
        f"({_SHARES}), so at least one end of a 95% interval is ±1 whatever the data",
    ),
    Definition(
        "goto",
        "goto evaluation",
        "steering to a target by feedback (docs/goto.md): per agent, targets at D from the start in 8 "
        "directions, the gain chosen by feedback at every control tick, against the open loop (gain 0) and "
        "fixed gains on the same replicates",
    ),
    Definition(
        "goto-d",
        "D",
        "an agent's displacement at gain 0 (replicate 0) over the design's distance duration, capped: how "
        "far its targets lie",
    ),
    Definition(
        "goto-reached",
        "reached",
        "a direction is reached when at least half of its replicates come within the arrival radius (a "
        f"fraction of D) of its target; an agent reaching {GOAL_DIRECTIONS} of 8 counts toward the goal",
    ),
)
#: Labels and units of the evolution settings the store records (others are shown by their key).
SETTING_LABELS: dict[str, tuple[str, str]] = {
    "population_size": ("population size μ", ""),
    "offspring_size": ("offspring per generation λ", ""),
    "generations": ("generations after the initial one", ""),
    "repetitions": ("repetitions (independent evolutions)", ""),
    "tournament_size": ("tournament size", ""),
    "crossover_probability": ("crossover probability", ""),
    "mutation_probability": ("mutation probability", ""),
    "body_mutation_probability": ("body mutation probability (of a mutated child)", ""),
    "elitism": ("elitism (the fittest always survives)", ""),
    "physics": ("physics", ""),
    "duration": ("evaluation duration (simulated)", "s"),
    "dynamics": ("CPG dynamics", ""),
}


def verdict(word: str, family: str = SINGLE_RUN) -> str:
    """A verdict word linked to its family's definition; unknown words raise."""
    if word not in VERDICT_MEANINGS[family]:
        raise MorphevoError(f"the report has no definition of the verdict {word!r} ({family})")
    return term(f"{FAMILY_KEYS[family]}-{slug(word)}", word)


def family(name: str, shown: str | None = None) -> str:
    """A verdict family linked to its definition."""
    return term(FAMILY_KEYS[name], shown or f"verdict {name}")


def criterion(name: str) -> str:
    """A criterion linked to its definition."""
    return term(f"criterion-{name}", name)


def physics(name: str) -> str:
    """A physics preset's name linked to its definition (``physics_definitions``)."""
    return term(f"physics-{slug(name)}", name)


def physics_definitions(names: Iterable[str]) -> list[Definition]:
    """A definition per physics name: what it is, as ``morphevo presets`` names it."""
    definitions = []
    for name in dict.fromkeys(names):
        try:
            settings = physics_settings(name)
        except MorphevoError:
            meaning = "not a preset of this version"
        else:
            meaning = (
                f"physics: integrator {settings.integrator}, timestep {settings.timestep * 1e3:g} ms, "
                f"control {CONTROL_RATE:g} Hz (morphevo presets)"
            )
        definitions.append(Definition(f"physics-{slug(name)}", name, meaning))
    return definitions


def describe_setup(setup: SteeringSetup) -> str:
    """A steering setup in words, with units (the physics linked to its definition)."""
    return (
        f"{describe_input(setup.input_hinge)}, dynamics {setup.dynamics}, physics {physics(setup.physics)}, "
        f"{setup.duration:g} s per run"
    )


def setting_rows(settings: Mapping[str, Any]) -> list[list[str]]:
    """The evolution settings as (setting, value) rows with units; the evaluations they make added."""
    rows = []
    for key, value in settings.items():
        label, unit = SETTING_LABELS.get(key, (key, ""))
        if key == "physics":
            shown = physics(str(value))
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
    """A short note that bootstrap intervals over ``n_robots`` robots are uninformative (empty when they
    are not)."""
    if n_robots >= MIN_ROBOTS_FOR_INTERVAL:
        return ""
    share = two_robot_share(n_robots)
    return f"Intervals over {n_robots} robots are {term('uninformative', 'uninformative')} ({share:.0%})."
