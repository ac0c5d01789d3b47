"""The command verdict: can an agent's commands turn it both ways (docs/steering-analysis.md, "The
command verdict")?

The statistical verdict (``significance``) asks the paper's question: does each steered gain move the
course turning rate away from the zero-gain replicates', the left gain to the left and the right gain to
the right? The feedback law of goto (docs/goto.md) needs something else: one command under which the
course turns left and one under which it turns right, gain 0 being a command like the others (the law
learns what each does). An agent whose gain 0 circles right at 3 deg/s and whose -1 turns it left at 11
deg/s can reach any bearing, although both its steered gains turn it left of gain 0.

- **Rate of a command** c: the mean m_c of its replicates' course turning rates, with Student's
  one-sample 95 % interval and two-sided p of m_c = 0 (``one_sample``).
- **Turns left**: some command with m_c >= ``MIN_EFFECT``; its p is the smallest |C| p_c / 2 of those
  (the one-sided p of m_c > 0, Bonferroni over the |C| commands: when no command turns left, the chance
  that any of them passes is at most |C| times alpha / |C|, so choosing the best one keeps the level).
  **Turns right** alike with m_c <= -``MIN_EFFECT``.
- **Verdict** per robot: its p is the larger of the two sides' (an intersection-union test: both must
  hold), Holm-corrected across the robots at ``ALPHA``: "turns both ways" when that is < ``ALPHA``;
  otherwise "one way" when one side's p < ``ALPHA`` (a description, not corrected across robots), else
  "no turn".
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from scipy import stats

from morphevo.analysis.significance import ALPHA, MIN_EFFECT, check_level, holm, turning_rates
from morphevo.analysis.trajectories import SteeringData
from morphevo.errors import MorphevoError
from morphevo.sim.course import Track


class CommandVerdict(StrEnum):
    BOTH_WAYS = "turns both ways"
    ONE_WAY = "one way"
    NO_TURN = "no turn"


@dataclass(frozen=True)
class CommandRate:
    """A command's mean course turning rate (deg/s, left positive), its interval [low, high], the
    two-sided p of a zero mean (not corrected) and its replicates."""

    command: float
    rate: float
    low: float
    high: float
    p: float
    n: int


@dataclass(frozen=True)
class RobotCommands:
    """A robot's command verdict: every command's rate (ascending command), the command that turns it
    left and the one that turns it right (None where no command does by the minimum effect with its
    side's p < alpha, not corrected across robots), the intersection-union p, that p Holm-corrected
    across the robots judged together, and the verdict."""

    robot_id: str
    rates: tuple[CommandRate, ...]
    left: float | None
    right: float | None
    p: float
    p_adjusted: float
    verdict: CommandVerdict


def one_sample(values: Sequence[float], confidence: float = 1 - ALPHA) -> tuple[float, float, float, float]:
    """Mean of ``values``, Student's confidence interval and the two-sided p of a zero mean.

    Two values or more. Without spread the mean is exact: p = 1 when it is 0, else p = 0 (the minimum
    effect keeps a mean of 1e-16 out of a verdict)."""
    a = np.asarray(values, dtype=float)
    if len(a) < 2:
        raise MorphevoError(f"a command's rate needs >= 2 replicates, got {len(a)}")
    if not np.isfinite(a).all():
        raise MorphevoError("the measure is not finite for every replicate")
    mean = float(a.mean())
    se = float(a.std(ddof=1)) / math.sqrt(len(a))
    if se == 0 or se <= 1e-12 * float(abs(a).max()):
        return mean, mean, mean, 1.0 if mean == 0 else 0.0
    p = float(2 * stats.t.sf(abs(mean) / se, len(a) - 1))
    half = float(stats.t.ppf(0.5 + confidence / 2, len(a) - 1)) * se
    return mean, mean - half, mean + half, p


def _side(rates: Sequence[CommandRate], sign: int, min_effect: float) -> tuple[float | None, float]:
    """The command turning the robot to ``sign`` (+1 left) by at least ``min_effect`` with the smallest
    p, and its one-sided p times the number of commands (1 and None when none turns it so far)."""
    turning = [r for r in rates if sign * r.rate >= min_effect]
    if not turning:
        return None, 1.0
    best = min(turning, key=lambda r: (r.p, -sign * r.rate))
    return best.command, min(1.0, len(rates) * best.p / 2)


def judge_command_values(
    robots: Mapping[str, Mapping[float, Sequence[float]]],
    *,
    alpha: float = ALPHA,
    min_effect: float = MIN_EFFECT,
) -> list[RobotCommands]:
    """Command verdicts from measure values: robot id -> command (gain) -> one value per replicate.

    Every robot needs two commands or more; they are judged together (Holm across them), in order."""
    check_level(alpha, min_effect)
    if not robots:
        raise MorphevoError("no robots to judge")
    judged = []
    for robot, by_command in robots.items():
        if len(by_command) < 2:
            raise MorphevoError(
                f"robot {robot}: the command verdict needs >= 2 commands, got {len(by_command)}"
            )
        rates = tuple(
            CommandRate(float(c), *one_sample(by_command[c], 1 - alpha), len(by_command[c]))
            for c in sorted(by_command)
        )
        (left, p_left), (right, p_right) = _side(rates, 1, min_effect), _side(rates, -1, min_effect)
        judged.append((robot, rates, left, right, p_left, p_right))
    adjusted = holm([max(p_left, p_right) for *_, p_left, p_right in judged])
    results = []
    for (robot, rates, left, right, p_left, p_right), q in zip(judged, adjusted, strict=True):
        if q < alpha:
            verdict = CommandVerdict.BOTH_WAYS
        elif min(p_left, p_right) < alpha:
            verdict = CommandVerdict.ONE_WAY
        else:
            verdict = CommandVerdict.NO_TURN
        shown = (left if p_left < alpha else None, right if p_right < alpha else None)
        results.append(RobotCommands(robot, rates, *shown, max(p_left, p_right), float(q), verdict))
    return results


def judge_commands(
    robots: Mapping[str, Mapping[float, Sequence[Track]]],
    *,
    alpha: float = ALPHA,
    min_effect: float = MIN_EFFECT,
) -> list[RobotCommands]:
    """Command verdicts from plain runs: robot id -> command -> the replicates' trajectories, each
    measured by ``course_turning_rate``."""
    return judge_command_values(turning_rates(robots), alpha=alpha, min_effect=min_effect)


def command_verdicts(
    data: SteeringData, *, alpha: float = ALPHA, min_effect: float = MIN_EFFECT
) -> list[RobotCommands]:
    """Command verdicts of a replicated folder (K >= 2), every gain of it a command, in its robot order."""
    if data.replicates < 2:
        raise MorphevoError(
            f"{data.folder}: one run per gain; the command verdict needs replicates (steer with "
            "--replicates K, K >= 2)"
        )
    runs = {robot_id: dict(robot.replicates) for robot_id, robot in data.robots.items()}
    return judge_commands(runs, alpha=alpha, min_effect=min_effect)
