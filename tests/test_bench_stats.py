import math

import pytest

from lerobot_djfm.bench.stats import mcnemar_p, mean_ci95, t_quantile_975, wilson_ci95


def test_mean_ci95_exact():
    mean, sd, half = mean_ci95([1.0, 2.0, 3.0, 4.0, 5.0])
    assert mean == 3.0 and sd == pytest.approx(math.sqrt(2.5))
    assert half == pytest.approx(2.776 * math.sqrt(2.5) / math.sqrt(5))
    one = mean_ci95([7.0])
    assert one[0] == 7.0 and math.isnan(one[1]) and math.isnan(one[2])
    with pytest.raises(ValueError):
        mean_ci95([])


def test_t_quantiles():
    assert t_quantile_975(1) == 12.706 and t_quantile_975(4) == 2.776 and t_quantile_975(1000) == 1.96
    with pytest.raises(ValueError, match="degrees of freedom"):
        t_quantile_975(0)


def test_wilson_exact_cases():
    # 20 episodes at 50%: the half-width the issue quotes (about +/- 0.2 at 95%).
    lo, hi = wilson_ci95(10, 20)
    assert (lo, hi) == pytest.approx((0.2993, 0.7007), abs=1e-4)
    assert wilson_ci95(0, 10)[0] == 0.0 and wilson_ci95(0, 10)[1] == pytest.approx(0.2775, abs=1e-4)
    assert wilson_ci95(100, 100)[1] == 1.0 and wilson_ci95(100, 100)[0] == pytest.approx(0.9630, abs=1e-4)
    with pytest.raises(ValueError, match="successes <= trials"):
        wilson_ci95(3, 2)


def test_mcnemar_exact_cases():
    assert mcnemar_p(0, 5) == pytest.approx(2 / 32)  # all 5 discordant pairs one way: 2 * (1/2)^5
    assert mcnemar_p(5, 0) == mcnemar_p(0, 5)
    assert mcnemar_p(1, 4) == pytest.approx(2 * (1 + 5) / 32)
    assert mcnemar_p(3, 3) == 1.0 and mcnemar_p(0, 0) == 1.0
    with pytest.raises(ValueError, match="got -1 and 2"):
        mcnemar_p(-1, 2)
