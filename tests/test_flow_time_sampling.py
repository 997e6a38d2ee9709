import pytest
import torch

from lerobot_djfm.flow.time_sampling import TIME_SAMPLERS, sample_time


def test_uniform_moments_and_range():
    torch.manual_seed(0)
    t = sample_time("uniform", 200_000)
    assert t.dtype == torch.float32 and t.shape == (200_000,)
    assert float(t.min()) >= 0.0 and float(t.max()) < 1.0
    assert abs(float(t.mean()) - 0.5) < 0.005
    assert abs(float(t.var()) - 1 / 12) < 0.002


@pytest.mark.parametrize("alpha", [0.2, 0.5, 2.0])
def test_beta_moments(alpha):
    torch.manual_seed(0)
    t = sample_time("beta", 200_000, alpha=alpha).double()
    assert float(t.min()) >= 0.0 and float(t.max()) <= 1.0
    assert not torch.isnan(t).any()
    # Beta(a, a): mean 1/2, variance 1 / (4 (2a + 1)).
    assert abs(float(t.mean()) - 0.5) < 0.005
    assert abs(float(t.var()) - 1 / (4 * (2 * alpha + 1))) < 0.003


def test_beta_02_is_u_shaped():
    torch.manual_seed(0)
    t = sample_time("beta", 200_000, alpha=0.2)
    counts = torch.histc(t, bins=10, min=0.0, max=1.0)
    # Mass piles up at both ends and is thinnest in the middle.
    assert counts[0] > 4 * counts[5] and counts[-1] > 4 * counts[4]
    assert counts[0] > counts[1] > counts[2] and counts[-1] > counts[-2] > counts[-3]
    # Exact Beta(0.2, 0.2) CDF at 0.1: mpmath.betainc(0.2, 0.2, 0, 0.1, regularized=True) = 0.33669.
    assert abs(float((t < 0.1).float().mean()) - 0.33669) < 0.005
    assert abs(float((t > 0.9).float().mean()) - 0.33669) < 0.005


def test_reproducible_with_seed():
    torch.manual_seed(3)
    a = sample_time("beta", 64)
    torch.manual_seed(3)
    b = sample_time("beta", 64)
    assert torch.equal(a, b)


def test_errors_name_the_value():
    with pytest.raises(ValueError, match="unknown time sampler 'logit'.*uniform, beta"):
        sample_time("logit", 4)
    with pytest.raises(ValueError, match="beta_alpha must be a finite number > 0.*-1"):
        sample_time("beta", 4, alpha=-1)
    with pytest.raises(ValueError, match="batch_size"):
        sample_time("uniform", 0)
    assert TIME_SAMPLERS == ("uniform", "beta")
