"""The telepresence space link: packets over the project's DelayModel (pure)."""

import numpy as np
import pytest

from oossim_ros.blocks.telepresence import packet as pk
from oossim_ros.blocks.telepresence.space_link import SpaceLink
from oossim_ros.config.blocks import SpaceLinkConfig
from oossim_ros.config.schema import ParameterError

T = 0.001


def _send(link, n, start=0):
    """Send packets start+1 … start+n (stamp = step time); the sequences received."""
    got = []
    for k in range(start, start + n):
        rx = link.push(pk.make(k + 1, k * T, (k, 0, 0), (0, 0, 0), (0, 0, 0), k * 1e-3, 0.0))
        got.append(rx.seq)
    return np.array(got)


def test_geostationary_profile():
    """Defaults: one-way 250–350 ms (+ ≤ 20 ms jitter), newest packet only (sequence never
    goes back), 1 % loss in bursts."""
    link = SpaceLink(SpaceLinkConfig(seed=7))
    n = 30000
    seq = _send(link, n)
    k = np.arange(1, n + 1)
    got = seq > 0
    age = (k - seq)[got]                            # steps since the held packet was sent
    assert np.all(np.diff(seq) >= 0)
    assert age.min() >= 250 and np.percentile(age, 99) <= 350 + 20 + 10
    assert np.percentile(age, 95) - np.percentile(age, 5) > 30      # it wanders
    s = link.stats
    assert s['reordered'] > 0.3 * n                 # 20 ms jitter at 1 kHz: most overtaken
    assert s['lost'] == pytest.approx(0.01 * n, rel=0.5)


def test_burst_loss_and_hold():
    """20 % loss in bursts of mean 10: the receiver holds the newest packet meanwhile, and the
    cumulative energy it holds only lags, never goes back."""
    link = SpaceLink(SpaceLinkConfig(delay_ms=100.0, variation_ms=0.0, jitter_ms=0.0,
                                     loss_probability=0.2, loss_burst_length=10.0, seed=3))
    n = 40000
    e = []
    for k in range(n):
        rx = link.push(pk.make(k + 1, k * T, (0, 0, 0), (0, 0, 0), (0, 0, 0), k * 1e-3, 0.0))
        e.append(rx.e_in)
    s = link.stats
    assert s['lost'] / n == pytest.approx(0.2, abs=0.03)
    assert s['held'] > 0.15 * n and s['reordered'] == 0
    assert np.all(np.diff(e) >= 0)


def test_retune_at_run_time():
    link = SpaceLink(SpaceLinkConfig(delay_ms=300.0, variation_ms=0.0, jitter_ms=0.0,
                                     loss_probability=0.0, seed=1))
    seq = _send(link, 2000)
    assert 2000 - seq[-1] == 300
    link.retune(delay_ms=100.0)
    seq = _send(link, 2000, start=2000)
    assert 4000 - seq[-1] == 100                    # reached (one sample per step)
    assert np.all(np.diff(seq) >= 0)
    with pytest.raises(ParameterError, match='loss_probability'):
        link.retune(loss_probability=0.9, loss_burst_length=2.0)
    assert link.config.loss_probability == 0.0      # nothing changed
    with pytest.raises(ValueError, match='seed'):
        link.retune(seed=3)


def test_same_seed_same_link():
    a, b, c = (SpaceLink(SpaceLinkConfig(seed=s)) for s in (5, 5, 6))
    sa, sb, sc = (_send(x, 5000) for x in (a, b, c))
    assert np.array_equal(sa, sb) and not np.array_equal(sa, sc)
