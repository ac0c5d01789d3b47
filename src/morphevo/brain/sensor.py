"""The sensory signal from the core's IMU (paper Eq. 3)."""

from __future__ import annotations

import math


def sensory_signal(fx: float, fy: float, gain: float) -> float:
    """Eq. 3: s = atan2(Fy, Fx) * (Fx + Fy) * gain.

    ``fx``, ``fy``: the x and y components of the core IMU's specific force (m/s^2, core frame, gravity
    included). The paper writes arctan(Fy / Fx); atan2 is the same angle made defined for Fx = 0
    (+-pi/2) and continued into Fx < 0 (a range of (-pi, pi]). ``gain`` is the paper's 1/20 with a sign:
    its runs use -0.05, 0 and +0.05. A non-finite reading gives a non-finite s.
    """
    return math.atan2(fy, fx) * (fx + fy) * gain
