"""The criteria of the study, computed from a result of SemiActiveCar or HydraulicCar.

comfort   f_c = mean over the four body corners of the RMS vertical acceleration over [T0, T1];
handling  f_h = mean over the four wheels of min over [T0, T1] of (wheel load / static load);
stroke    the largest travel of any damper beyond its free stroke (0 while all stay inside).

The study minimises f_c + PENALTY*stroke for comfort and -f_h + PENALTY*stroke for handling
(a penalty proportional to the violation). The same criteria, written in the criteria vocabulary
of `mph optimize`, are EXPRESSIONS; tests/vehicle checks that both give the same numbers.
The RMS and the minimum are taken on the output grid (the models' Interval, 5 ms).
"""

from __future__ import annotations

import numpy as np

T0, T1 = 2.0, 12.0
"""Evaluation window, s: the first 2 s (the road fading in, the controller's filters settling) are left out."""
PENALTY = 100.0
"""Weight of the stroke violation (per metre), in the unit of the criterion it is added to."""
CORNERS = range(1, 5)

EXPRESSIONS = {
    "comfort": "(" + " + ".join(f"rms(body.a[{i}], {T0:g}, {T1:g})" for i in CORNERS) + ") / 4",
    "handling": "(" + " + ".join(f"min(tyre[{i}].loadRatio, {T0:g}, {T1:g})" for i in CORNERS) + ") / 4",
    "stroke": "max(" + " + ".join(f"damper[{i}].strokeViolation" for i in CORNERS) + f", {T0:g}, {T1:g})",
}
"""The criteria as `mph optimize` criteria expressions (the stroke one sums the violations: at most
one damper is usually out, and the sum bounds the largest from above)."""


def _window(result, t0: float, t1: float) -> np.ndarray:
    t = np.asarray(result.t, dtype=float)
    return (t >= t0) & (t <= t1)


def comfort(result, t0: float = T0, t1: float = T1) -> float:
    """Mean over the body corners of the RMS vertical acceleration over [t0, t1], m/s2."""
    inside = _window(result, t0, t1)
    return float(np.mean([np.sqrt(np.mean(np.asarray(result[f"body.a[{i}]"])[inside] ** 2)) for i in CORNERS]))


def handling(result, t0: float = T0, t1: float = T1) -> float:
    """Mean over the wheels of the smallest wheel-load ratio over [t0, t1] (1 = static load)."""
    inside = _window(result, t0, t1)
    return float(np.mean([np.asarray(result[f"tyre[{i}].loadRatio"])[inside].min() for i in CORNERS]))


def stroke(result, t0: float = T0, t1: float = T1) -> float:
    """Largest travel beyond the free stroke of any damper over [t0, t1], m."""
    inside = _window(result, t0, t1)
    return float(max(np.asarray(result[f"damper[{i}].strokeViolation"])[inside].max() for i in CORNERS))


def all_criteria(result, t0: float = T0, t1: float = T1) -> dict[str, float]:
    """comfort, handling and stroke of one run."""
    return {"comfort": comfort(result, t0, t1), "handling": handling(result, t0, t1),
            "stroke": stroke(result, t0, t1)}
