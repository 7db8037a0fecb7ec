"""`mph simulate` reports the events in its summary line."""

import re

from event_support import EXAMPLES


def test_simulate_summary_counts_the_events(mph, tmp_path):
    run = mph("simulate", EXAMPLES / "events" / "SampledPI.mph", "-o", tmp_path / "out.csv")
    assert run.returncode == 0, run.stderr
    # 30 samples at k*0.1 up to StopTime = 3, all of them time events
    assert re.search(r"\b30 events \(0 state, 30 time\)", run.stdout), run.stdout
