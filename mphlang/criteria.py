"""Criteria over a simulation result: `parse("max(c.v) / final(c.v)")`, `rms("c.v", 0, 1)`, ...

The vocabulary and its rules are in `runtime.analysis.criteria` (numpy only, so criteria run
on sweep and optimization workers); this module is the API's name for it.
"""

from .runtime.analysis.criteria import (  # noqa: F401 - the public names
    Criterion,
    CriterionError,
    at,
    criteria_map,
    criterion,
    evaluate_all,
    final,
    initial,
    integral,
    maximum,
    mean,
    minimum,
    overshoot,
    parse,
    rms,
    settling_time,
)

max = maximum  # noqa: A001 - the criterion names of the vocabulary
min = minimum  # noqa: A001
