"""DelayModel: constant, time-varying, jittered and lossy delay channels; factory."""


import numpy as np
import pytest

from oossim_ros.blocks.delay.delay_line import DelayLine, DelayModel
from oossim_ros.config.blocks import DelayConfig
from oossim_ros.config.schema import ParameterError

T = 1e-3                     # the models below at 1 ms: x ms = x samples


def in_samples(delay: int, variation: int = 0, variation_period: int = 1000, jitter: int = 0,
               fill: str = 'first', **kw) -> DelayModel:
    """The model of these delay, variation (period) and jitter in samples at T."""
    return DelayModel.from_params(control_period=T, delay_ms=delay * 1.0,
                                  variation_ms=variation * 1.0,
                                  variation_period=variation_period * T, jitter_ms=jitter * 1.0,
                                  initial_fill=fill, **kw)


def run(model: DelayModel, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Feed input j = [j]; return output source indices, last_delay, held flags and
    arrival steps (-1 if lost)."""
    src, delay, held, arrival = np.empty(n), np.empty(n, int), np.zeros(n, bool), np.empty(n, int)
    for k in range(n):
        h = model.held
        src[k] = model.push(np.array([float(k)]))[0]
        delay[k], held[k] = model.last_delay, model.held > h
        arrival[k] = -1 if model.last_arrival is None else model.last_arrival
    return src, delay, held, arrival


def newest_arrived(arrival: np.ndarray, fill: float) -> np.ndarray:
    """Oracle: output(k) = max{j : arrival_j <= k, not lost}, else the fill."""
    n = len(arrival)
    best = np.full(n, -1)
    ok = (arrival >= 0) & (arrival < n)
    np.maximum.at(best, arrival[ok], np.flatnonzero(ok))
    best = np.maximum.accumulate(best)
    return np.where(best >= 0, best, fill)


@pytest.mark.parametrize('kw', [
    dict(jitter=10), dict(variation=8, variation_kind='sine', variation_period=15),
    dict(variation=8, variation_kind='random', variation_period=50, jitter=3,
         loss_probability=0.3, loss_burst_length=4)])
def test_output_is_newest_arrived_input(kw):
    src, _, _, arrival = run(in_samples(10, seed=4, **kw), 5000)
    assert np.array_equal(src, newest_arrived(arrival, 0.0))


@pytest.mark.parametrize('fill', ['first', 'zero'])
@pytest.mark.parametrize('mu', [0, 1, 3, 17])
def test_constant_equals_delay_line(mu, fill):
    line, model = DelayLine(mu, fill), in_samples(mu, fill=fill)
    rng = np.random.default_rng(mu)
    for k in range(200):
        x = rng.normal(size=6)
        assert np.array_equal(model.push(x), line.push(x))
        assert model.last_delay == mu
    assert model.held == model.lost == model.reordered == 0


@pytest.mark.parametrize('kind,period', [('sine', 200), ('sine', 15), ('random', 500)])
def test_time_varying_bounded_monotone(kind, period):
    m = in_samples(12, variation=8, variation_kind=kind, variation_period=period, seed=3)
    src, delay, _, _ = run(m, 5000)
    assert (m.mu_min, m.mu_max) == (4, 20)
    assert delay.min() >= 4 and delay.max() <= 20
    assert np.all(np.diff(src) >= 0)
    assert delay.min() == 4 and delay.max() == 20  # the drift covers the range
    if period == 15:  # slope 2πA/P > 1 sample/step: arrivals overtake each other
        assert m.reordered > 0


def test_sine_reaches_both_bounds_each_period():
    m = in_samples(10, variation=5, variation_kind='sine', variation_period=400)
    _, delay, held, _ = run(m, 1200)
    for p in range(1, 3):
        window = delay[400 * p:400 * (p + 1)]
        assert window.min() == 5 and window.max() == 15
    assert held.any()  # a growing delay spreads the arrivals: some steps hold


def test_same_seed_same_output_other_seed_differs():
    kw = dict(variation=6, variation_kind='random', variation_period=300, jitter=3,
              loss_probability=0.05, loss_burst_length=3)
    a, b, c = (run(in_samples(8, seed=s, **kw), 3000) for s in (7, 7, 8))
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert not np.array_equal(a[0], c[0])


def test_jitter_bounded_monotone_and_reorders():
    for kind in ('uniform', 'normal'):
        m = in_samples(2, jitter=10, jitter_kind=kind, seed=1)
        src, delay, _, arrival = run(m, 11000)
        assert delay.min() >= 2 and delay.max() <= 12
        assert np.all(np.diff(src) >= 0)
        assert m.reordered > 0 and m.lost == 0
        extra = np.bincount(arrival - np.arange(11000) - 2, minlength=11)
        assert len(extra) == 11 and extra.all()  # per-message extra delay covers 0..J
        if kind == 'uniform':
            assert np.all(np.abs(extra - 1000) < 150)
        else:
            assert extra[5] > 2 * extra[1] and abs(extra[:5].sum() - extra[6:].sum()) < 300


def runs_of(flags: np.ndarray) -> np.ndarray:
    """Lengths of the runs of True."""
    edges = np.diff(np.concatenate([[0], flags.astype(int), [0]]))
    return np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)


@pytest.mark.parametrize('burst', [0.0, 5.0])
def test_loss_fraction_hold_last_and_bursts(burst):
    n, p, mu = 20000, 0.2, 4
    m = in_samples(mu, loss_probability=p, loss_burst_length=burst, seed=11)
    src, _, held, _ = run(m, n)
    # constant delay: each lost message is exactly one held step, mu steps later
    step_repeats = np.diff(src[mu:]) == 0
    assert abs(step_repeats.mean() - p) < (0.02 if burst == 0 else 0.03)
    assert abs(m.lost / n - p) < 0.02
    assert np.array_equal(held[mu + 1:], step_repeats)
    assert np.all(src[1:][held[1:]] == src[:-1][held[1:]])
    assert np.all(np.diff(src) >= 0)
    mean_burst = runs_of(step_repeats).mean()
    expected = burst if burst else 1 / (1 - p)
    assert abs(mean_burst - expected) < 0.2 * expected


def test_bursty_with_independent_burst_length_matches_bernoulli_statistics():
    p = 0.3
    m = in_samples(0, loss_probability=p, loss_burst_length=1 / (1 - p), seed=2)
    src, _, _, _ = run(m, 20000)
    assert abs(runs_of(np.diff(src) == 0).mean() - 1 / (1 - p)) < 0.1


def test_factory_converts_units():
    m = DelayModel.from_params(control_period=0.004, delay_ms=20.4, variation_ms=8.0,
                               variation_kind='sine', variation_period=2.0, jitter_ms=6.0,
                               loss_probability=0.1, loss_burst_length=4.0, initial_fill='zero',
                               seed=5)
    assert (m.delay, m.variation, m.variation_period, m.jitter) == (5, 2, 500, 2)
    assert (m.loss_probability, m.loss_burst_length, m.fill, m.seed) == (0.1, 4.0, 'zero', 5)
    assert np.array_equal(m.push(np.ones(3)), np.zeros(3))


@pytest.mark.parametrize('override,name', [
    (dict(control_period=0.0), 'control_period'),
    (dict(delay_ms=-1.0), 'delay_ms'),
    (dict(variation_ms=30.0), 'variation_ms'),
    (dict(variation_kind='square'), 'variation_kind'),
    (dict(variation_kind='none'), 'variation_kind'),
    (dict(variation_period=0.001), 'variation_period'),
    (dict(jitter_ms=float('nan')), 'jitter_ms'),
    (dict(jitter_kind='pareto'), 'jitter_kind'),
    (dict(loss_probability=1.0), 'loss_probability'),
    (dict(loss_burst_length=0.5), 'loss_burst_length'),
    (dict(loss_probability=0.7, loss_burst_length=2.0), 'loss_probability'),
    (dict(initial_fill='last'), 'initial_fill'),
    (dict(seed=-1), 'seed'),
])
def test_config_validation_names_the_parameter(override, name):
    kw = dict(control_period=0.001, delay_ms=20.0, variation_ms=5.0, variation_kind='sine',
              variation_period=1.0, jitter_ms=2.0, loss_probability=0.1,
              loss_burst_length=3.0, initial_fill='first', seed=0)
    DelayConfig.from_values(kw)
    with pytest.raises(ParameterError, match=rf"^parameter '{name}' = "):
        DelayConfig.from_values({**kw, **override})


def test_missing_steps_and_a_shortened_delay():
    """realtime: inputs may skip steps (a node takes the newest); what arrived meanwhile is
    still output in order, and ``shorten`` takes samples off µ, never below 0."""
    m = in_samples(5)
    outs = [m.push(np.array([float(k)]), step=k)[0] for k in (0, 1, 2, 4, 7, 8, 9, 10)]
    assert outs == [0.0, 0.0, 0.0, 0.0, 2.0, 2.0, 4.0, 4.0]
    assert m.last_delay == 6            # output 4 at step 10: 2, 3 never came (no 5, 6)
    s = in_samples(5)
    got = [s.push(np.array([float(k)]), shorten=2)[0] for k in range(8)]
    assert got == [0.0, 0.0, 0.0, 0.0, 1.0, 2.0, 3.0, 4.0] and s.last_delay == 3
    z = in_samples(2)
    assert [z.push(np.array([float(k)]), shorten=9)[0] for k in range(3)] == [0.0, 1.0, 2.0]


@pytest.mark.parametrize('start, new', [(5, 12), (12, 3)])
def test_delay_change_slews_one_sample_per_step(start, new):
    """A live delay change: the output never goes back, never repeats a sample more than
    once in a row and never leaves out more than one input per step; then the new delay."""
    m = in_samples(start)
    idx = []
    for k in range(80):
        if k == 30:
            m.retune(new, 0, 0, 0.0, 0.0)
        idx.append(m.push(np.array([float(k)]))[0])
    d = np.diff(idx[35:])
    assert np.all(d >= 0) and np.all(d <= 2)
    assert not np.any((d[:-1] == 0) & (d[1:] == 0))          # no sample held twice
    assert m.last_delay == new and idx[-1] == 79 - new


def test_delay_retune_refuses_an_invalid_setting_and_keeps_the_old():
    m = in_samples(5, variation=2, variation_kind='sine')
    with pytest.raises(ValueError, match='variation'):
        m.retune(1, 2, 0, 0.0, 0.0)
    assert m.variation == 2 and m._target == 5
