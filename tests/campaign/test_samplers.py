"""The samplers of ``[search]`` (avtest.campaign.samplers) on the unit box, without a simulator:
repeatable for a seed, points in the box, None values accepted, the Gaussian process's posterior
against a direct computation, and the adaptive samplers beating random sampling."""

from __future__ import annotations

import math

import numpy as np
import pytest

from avtest.campaign.samplers import (
    SAMPLERS,
    BayesSampler,
    CrossEntropySampler,
    RandomSampler,
)

METHODS = sorted(SAMPLERS)


def _objective(p: np.ndarray) -> float | None:
    """A smooth objective, not measured (None) in a strip of the box."""
    if p[0] > 0.85:
        return None
    return float(np.sin(3 * p).sum() + ((p - 0.3) ** 2).sum())


def _rounds(sampler, rounds: int, batch: int) -> list[list[np.ndarray]]:
    """Every round's proposals, each told its objective."""
    out = []
    for _ in range(rounds):
        points = sampler.propose(batch)
        out.append(points)
        sampler.observe(points, [_objective(p) for p in points])
    return out


def test_the_registry_names_the_three_samplers():
    assert SAMPLERS == {
        "random": RandomSampler,
        "cross-entropy": CrossEntropySampler,
        "bayes": BayesSampler,
    }


@pytest.mark.parametrize("method", METHODS)
def test_the_same_seed_and_values_give_the_same_points(method):
    first = _rounds(SAMPLERS[method](2, 7), 5, 3)
    second = _rounds(SAMPLERS[method](2, 7), 5, 3)
    assert len(first) == 5
    for a, b in zip(first, second, strict=True):
        assert len(a) == len(b) == 3
        for p, q in zip(a, b, strict=True):
            assert np.array_equal(p, q)
    other = _rounds(SAMPLERS[method](2, 8), 5, 3)
    assert not np.array_equal(first[0][0], other[0][0])  # the seed matters


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("dims", [1, 2, 3])
def test_points_are_in_the_unit_box_with_the_right_shape(method, dims):
    sampler = SAMPLERS[method](dims, 3)
    # a corner objective pushes the adaptive samplers against the box's faces
    for _ in range(6):
        points = sampler.propose(4)
        assert len(points) == 4
        for p in points:
            assert isinstance(p, np.ndarray) and p.shape == (dims,)
            assert np.all(np.isfinite(p)) and np.all((p >= 0.0) & (p <= 1.0)), p
        sampler.observe(points, [float(((p - 1.0) ** 2).sum()) for p in points])
    assert len(sampler.points) == len(sampler.values) == 24
    # a batch of one and a batch larger than the points so far
    assert len(sampler.propose(1)) == 1 and len(sampler.propose(30)) == 30


@pytest.mark.parametrize("method", METHODS)
def test_none_values_are_accepted(method):
    sampler = SAMPLERS[method](2, 5)
    # nothing measured yet: still proposes
    points = sampler.propose(4)
    sampler.observe(points, [None] * 4)
    points = sampler.propose(4)
    assert len(points) == 4 and all(np.all((p >= 0) & (p <= 1)) for p in points)
    # one measured value among Nones (too few to fit anything)
    sampler.observe(points, [None, 1.0, None, None])
    points = sampler.propose(4)
    assert len(points) == 4
    # mixed values, then more rounds
    sampler.observe(points, [0.5, None, 2.0, None])
    for round_points in _rounds(sampler, 3, 4):
        assert all(p.shape == (2,) and np.all((p >= 0) & (p <= 1)) for p in round_points)
    x, y = sampler._measured()
    assert len(y) == sum(v is not None for v in sampler.values) and x.shape == (len(y), 2)


def test_cross_entropy_fits_only_measured_values():
    ce = CrossEntropySampler(2, 1)
    ce.observe([np.array([0.1, 0.1]), np.array([0.9, 0.9])], [None, 3.0])
    assert not ce.fitted  # one measured value: still the uniform start
    ce.observe([np.array([0.2, 0.8]), np.array([0.3, 0.7])], [1.0, None])
    assert ce.fitted
    # the elite of two measured values, (0.9, 0.9) and (0.2, 0.8): both (at least two),
    # std floored at min_std
    assert np.allclose(ce.mean, [0.55, 0.85]) and np.all(ce.std >= ce.min_std)


def test_a_bayes_batch_spreads_out():
    sampler = BayesSampler(2, 4)
    _rounds(sampler, 2, 4)
    batch = sampler.propose(4)
    distances = [np.linalg.norm(a - b) for i, a in enumerate(batch) for b in batch[i + 1 :]]
    assert min(distances) > 0.01  # the kriging believer: no point chosen twice


# --- the Gaussian process's posterior --------------------------------------------------------


def _training(n: int = 8, seed: int = 11) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    x = rng.random((n, 2))
    y = 3.0 + 2.0 * np.sin(4 * x[:, 0]) * np.cos(3 * x[:, 1])
    return x, y


def _direct_posterior(x, y, at, length_scale, noise):
    """The GP posterior written out: the kernel matrix by loops, numpy.linalg.solve."""
    n = len(x)
    mu, sd = float(np.mean(y)), float(np.std(y))
    z = [(v - mu) / sd for v in y]

    def k(a, b):
        d2 = sum((a[i] - b[i]) ** 2 for i in range(len(a)))
        return math.exp(-0.5 * d2 / length_scale**2)

    kxx = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            kxx[i, j] = k(x[i], x[j]) + (noise if i == j else 0.0)
    means, stds = [], []
    for point in at:
        ks = np.array([k(point, x[j]) for j in range(n)])
        means.append(mu + sd * float(ks @ np.linalg.solve(kxx, np.array(z))))
        var = 1.0 - float(ks @ np.linalg.solve(kxx, ks))
        stds.append(sd * math.sqrt(max(var, 0.0)))
    return np.array(means), np.array(stds)


def test_the_posterior_interpolates_the_training_points():
    x, y = _training()
    gp = BayesSampler(2, 0, noise=1e-6)
    mean, std = gp.posterior(x, y, x)
    sd = float(np.std(y))
    assert mean.shape == std.shape == (len(x),)
    assert np.allclose(mean, y, atol=1e-3 * sd)
    assert np.all(std < 0.01 * sd)


def test_far_from_the_data_the_posterior_is_the_standardised_prior():
    x, y = _training()
    gp = BayesSampler(2, 0)
    far = np.array([[5.0, 5.0], [-4.0, 3.0], [0.5, 10.0]])
    mean, std = gp.posterior(x, y, far)
    assert np.allclose(std, np.std(y), rtol=1e-6)
    assert np.allclose(mean, np.mean(y), atol=1e-6)
    # and in between, less sure than at the data, surer than the prior
    _, mid = gp.posterior(x, y, np.array([[0.5, 0.5]]))
    assert 0 < mid[0] < np.std(y)


@pytest.mark.parametrize("length_scale, noise", [(0.2, 1e-4), (0.5, 1e-2), (0.1, 1e-6)])
def test_the_posterior_is_the_direct_computation(length_scale, noise):
    x, y = _training(10, seed=3)
    at = np.random.default_rng(9).random((25, 2))
    at = np.vstack([at, x[:3], [[2.0, 2.0]]])  # at some training points and far away too
    gp = BayesSampler(2, 0, length_scale=length_scale, noise=noise)
    mean, std = gp.posterior(x, y, at)
    want_mean, want_std = _direct_posterior(x, y, at, length_scale, noise)
    assert np.allclose(mean, want_mean, rtol=1e-6, atol=1e-8)
    # the sampler floors the variance at 1e-12 (standardised): std ≥ sd·1e-6
    assert np.allclose(std, want_std, rtol=1e-5, atol=2e-6 * np.std(y))


def test_a_constant_objective_has_a_finite_posterior():
    x, _ = _training(5)
    y = np.full(5, 2.5)  # sd 0: standardised with 1
    mean, std = BayesSampler(2, 0).posterior(x, y, np.array([[0.3, 0.3], [9.0, 9.0]]))
    assert np.allclose(mean, 2.5) and np.all(np.isfinite(std))
    sampler = BayesSampler(2, 1)
    sampler.observe(list(x), list(y))
    assert all(np.all((p >= 0) & (p <= 1)) for p in sampler.propose(3))


# --- finding the minimum ---------------------------------------------------------------------

EVALUATIONS, BATCH = 40, 4


def _best(method: str, seed: int, centre: np.ndarray) -> float:
    """The least value found in EVALUATIONS of ‖p − centre‖² (batches of BATCH)."""
    sampler = SAMPLERS[method](len(centre), seed)
    best = math.inf
    while len(sampler.values) < EVALUATIONS:
        points = sampler.propose(min(BATCH, EVALUATIONS - len(sampler.values)))
        values = [float(((p - centre) ** 2).sum()) for p in points]
        sampler.observe(points, values)
        best = min(best, *values)
    return best


def _random_median(centre: np.ndarray) -> float:
    return float(np.median([_best("random", seed, centre) for seed in range(20)]))


INSIDE = np.array([0.2, 0.7])
CORNER = np.array([1.0, 0.0])


def test_cross_entropy_beats_random_sampling_inside_the_box():
    random = _random_median(INSIDE)  # ≈ 6e-3 (one point of 40 within ~0.08 of the minimum)
    # the geometric mean over 5 seeds (the best values spread over orders of magnitude; on 100
    # groups of 5 seeds it is below a third of random's median in 96 %, below half in all)
    found = [_best("cross-entropy", seed, INSIDE) for seed in range(5)]
    assert math.exp(np.mean(np.log(found))) < random / 2, (found, random)


@pytest.mark.parametrize("centre", [INSIDE, CORNER], ids=["inside", "corner"])
def test_bayes_beats_random_sampling(centre):
    random = _random_median(centre)
    found = [_best("bayes", seed, centre) for seed in range(5)]
    # typically ~5e-5 against random's ~6e-3 (inside) and ~2e-2 (corner)
    assert np.mean(found) < random / 20, (found, random)
