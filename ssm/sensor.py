"""The target sensor of section 3.2.2 (eq. 3.1): perfect, or imperfect as in section 4.5.2.

Targets are distinguishable, so a measurement says, for each target, either "not seen" or
"seen in cell c" (c inside the footprint Delta). The imperfect sensor errs per target per
step: a target inside Delta is missed with probability p(0|1) (false negative, 5 %), and a
target outside Delta is reported with probability p(1|0) (false positive, 0.2 %) at a cell
drawn uniformly from Delta.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

NOT_SEEN = -1


@dataclass(frozen=True)
class SensorModel:
    false_positive: float = 0.0  # p(1|0) per target per step
    false_negative: float = 0.0  # p(0|1) per target per step

    def measure(
        self,
        target_cells: np.ndarray,
        inside: np.ndarray,
        delta: np.ndarray,
        rng: np.random.Generator,
    ) -> np.ndarray:
        """One step of measurements: for each target the reported cell or ``NOT_SEEN``.

        ``inside[l]`` says whether target l is in Delta (the cells ``delta``). Two uniforms are
        drawn per target every step whatever happens, so the random stream (and with it every
        other target's measurements) does not depend on where the vehicles fly.
        """
        n = len(target_cells)
        u = rng.random((2, n))
        if len(delta) == 0:  # every footprint off the arena: nothing to see, no ghost
            return np.full(n, NOT_SEEN, dtype=np.int64)
        seen = np.where(inside, u[0] >= self.false_negative, u[0] < self.false_positive)
        ghost = delta[np.minimum((u[1] * len(delta)).astype(np.int64), len(delta) - 1)]
        reported = np.where(inside, target_cells, ghost)
        return np.where(seen, reported, NOT_SEEN)


def sensor_for(scenario) -> SensorModel:
    s = scenario.sensor
    if s.model == "perfect":
        return SensorModel(0.0, 0.0)
    return SensorModel(s.false_positive, s.false_negative)
