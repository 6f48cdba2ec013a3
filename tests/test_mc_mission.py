"""The campaign machinery on the real mission runner (short runs of the sample mission with the
Monte Carlo dispersions): every dispersed case is valid, and 1 and 2 workers agree bit for bit."""

import numpy as np
import pytest

from conftest import monte_carlo_within

from heliotrope import mc

from heliotrope import mission  # noqa: F401  (the runner under test)


def _scenario() -> dict:
    return monte_carlo_within(0.05)


def test_dispersed_sample_mission_is_deterministic_on_the_real_runner():
    s = _scenario()
    disp = mc.parse_dispersions(s)
    assert len(disp) >= 10
    validate = mc._mission_validator(mc.DEFAULT_RUNNER)
    assert validate is not None
    for i in range(20):                         # every dispersed case passes the mission's own checks
        validate(mc.apply_sample(s, mc.sample_run(disp, mc.run_seed(0, i))))
    one = mc.run_campaign(s, 4, hours=0.05, executor=mc.LocalExecutor(1))
    two = mc.run_campaign(s, 4, hours=0.05, executor=mc.LocalExecutor(2))
    assert (one["status"] == "ok").all(), one["error"].tolist()
    for k in mc.SUMMARY_KEYS:
        assert k in one.columns
        if k != "wall_time_s":
            assert np.array_equal(one[k].to_numpy().view(np.uint64), two[k].to_numpy().view(np.uint64)), k
    assert one["energy_generated_wh"].nunique() > 1        # the dispersions reach the simulation
