"""A reselection that keeps the dummy choice is not asked for again at every step.

In the slider-crank the chosen block's conditioning falls far below the best columns'
(SWITCH_RATIO) while the structure stage keeps its choice (stateSelect priorities): asking at
every step redid the dummy-derivative choice ~470 times in 2 s of simulation.
"""

from __future__ import annotations

from pathlib import Path

import mphlang
from mphlang.runtime import loop

MODEL = Path(__file__).resolve().parents[2] / "models" / "mechanical" / "SliderCrank.mph"


def test_kept_choice_is_retried_only_after_backoff():
    model = mphlang.load(str(MODEL))
    system = model.system
    calls = []
    original = system.reselect

    def counting(values):
        calls.append(values)
        return original(values)

    system.reselect = counting
    try:
        r = model.simulate(stop=1.0)
    finally:
        system.reselect = original
    assert r.status == "success"
    steps = r.stats["steps"]
    assert len(calls) <= steps / loop.FUTILE_STEPS + 5, (len(calls), steps)
