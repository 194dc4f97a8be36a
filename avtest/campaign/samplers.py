"""Samplers that choose scenario parameters from the results so far (the search of ``[search]``).

Each sampler works on the unit box [0, 1]^d (the search scales it to the parameters' ranges),
proposes points in batches and is told the objective of each (lower is better for the search,
i.e. closer to a failure; None: not measured, e.g. the run never reached the situation):

* ``random``: uniform points, independent of the results (the baseline);
* ``cross-entropy``: the cross-entropy method (Rubinstein): after each batch, a Gaussian per
  coordinate fitted to the elite (the best ``elite`` fraction of every point so far), smoothed
  with the previous one, and the next batch drawn from it (truncated to the box). Its standard
  deviation is kept at least ``min_std`` of the box: with a budget of tens of runs a narrower
  Gaussian stops short of a failure region in a corner of the box (on a model of the lane
  change's merge_lift_off corner, 100 seeds of 20 runs: min_std 0.02 found it in 12 %, 0.15 in
  35 %, random sampling 20 %, ``bayes`` 100 %);
* ``bayes``: Bayesian optimisation with a Gaussian process (squared-exponential kernel on the
  box, the objective standardised) and the lower confidence bound μ − κσ as acquisition,
  minimised over random candidates; a batch is chosen one point at a time, each chosen point
  added with its predicted mean (the "kriging believer"), so a batch spreads out.

The same seed gives the same points for the same results.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence

import numpy as np

__all__ = ["Sampler", "RandomSampler", "CrossEntropySampler", "BayesSampler", "SAMPLERS"]


class Sampler(ABC):
    """Proposes points of [0, 1]^dims and learns from their objective values."""

    def __init__(self, dims: int, seed: int):
        self.dims = dims
        self.rng = np.random.default_rng(seed)
        self.points: list[np.ndarray] = []
        self.values: list[float | None] = []

    @abstractmethod
    def propose(self, n: int) -> list[np.ndarray]:
        """The next n points."""

    def observe(self, points: Sequence[np.ndarray], values: Sequence[float | None]) -> None:
        """The objective of each proposed point (None: not measured)."""
        self.points += [np.asarray(p, dtype=float) for p in points]
        self.values += list(values)

    def _uniform(self, n: int) -> list[np.ndarray]:
        return [self.rng.random(self.dims) for _ in range(n)]

    def _measured(self) -> tuple[np.ndarray, np.ndarray]:
        pairs = [(p, v) for p, v in zip(self.points, self.values, strict=True) if v is not None]
        if not pairs:
            return np.zeros((0, self.dims)), np.zeros(0)
        return np.array([p for p, _ in pairs]), np.array([v for _, v in pairs], dtype=float)


class RandomSampler(Sampler):
    """Uniform points on the box, whatever the results."""

    def propose(self, n: int) -> list[np.ndarray]:
        return self._uniform(n)


class CrossEntropySampler(Sampler):
    """The cross-entropy method: a Gaussian per coordinate fitted to the elite points."""

    def __init__(
        self,
        dims: int,
        seed: int,
        elite: float = 0.25,
        smoothing: float = 1.0,
        min_std: float = 0.15,
    ):
        super().__init__(dims, seed)
        self.elite, self.smoothing, self.min_std = elite, smoothing, min_std
        self.mean = np.full(dims, 0.5)
        self.std = np.full(dims, 0.5)
        self.fitted = False

    def observe(self, points: Sequence[np.ndarray], values: Sequence[float | None]) -> None:
        super().observe(points, values)
        x, y = self._measured()
        if len(y) < 2:
            return
        k = max(2, math.ceil(self.elite * len(y)))
        best = x[np.argsort(y, kind="stable")[:k]]
        mean, std = best.mean(axis=0), np.maximum(best.std(axis=0), self.min_std)
        if not self.fitted:  # the first fit replaces the uniform start
            self.mean, self.std, self.fitted = mean, std, True
            return
        a = self.smoothing
        self.mean = a * mean + (1 - a) * self.mean
        self.std = np.maximum(a * std + (1 - a) * self.std, self.min_std)

    def propose(self, n: int) -> list[np.ndarray]:
        if not self.fitted:
            return self._uniform(n)
        out = []
        for _ in range(n):
            for _attempt in range(100):  # truncated to the box by rejection
                p = self.rng.normal(self.mean, self.std)
                if np.all((p >= 0) & (p <= 1)):
                    break
            out.append(np.clip(p, 0.0, 1.0))
        return out


class BayesSampler(Sampler):
    """Gaussian-process regression of the objective, lower confidence bound acquisition."""

    def __init__(
        self,
        dims: int,
        seed: int,
        length_scale: float = 0.2,
        kappa: float = 2.0,
        candidates: int = 2000,
        noise: float = 1e-4,
    ):
        super().__init__(dims, seed)
        self.length_scale, self.kappa = length_scale, kappa
        self.candidates, self.noise = candidates, noise

    def _kernel(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        d2 = ((a[:, None, :] - b[None, :, :]) ** 2).sum(axis=2)
        return np.exp(-0.5 * d2 / self.length_scale**2)

    def posterior(self, x: np.ndarray, y: np.ndarray, at: np.ndarray):
        """Mean and standard deviation of the GP fitted to (x, y) at the points ``at``, in the
        units of y (y standardised for the fit)."""
        mu_y, sd_y = float(y.mean()), float(y.std()) or 1.0
        z = (y - mu_y) / sd_y
        k = self._kernel(x, x) + self.noise * np.eye(len(x))
        chol = np.linalg.cholesky(k)
        alpha = np.linalg.solve(chol.T, np.linalg.solve(chol, z))
        ks = self._kernel(at, x)
        mean = ks @ alpha
        v = np.linalg.solve(chol, ks.T)
        var = np.maximum(1.0 - (v**2).sum(axis=0), 1e-12)
        return mu_y + sd_y * mean, sd_y * np.sqrt(var)

    def propose(self, n: int) -> list[np.ndarray]:
        x, y = self._measured()
        if len(y) < 2:
            return self._uniform(n)
        out = []
        for _ in range(n):
            cand = self.rng.random((self.candidates, self.dims))
            mean, std = self.posterior(x, y, cand)
            best = cand[int(np.argmin(mean - self.kappa * std))]
            out.append(best)
            believed, _ = self.posterior(x, y, best[None, :])
            x, y = np.vstack([x, best]), np.append(y, believed[0])
        return out


SAMPLERS: dict[str, type[Sampler]] = {
    "random": RandomSampler,
    "cross-entropy": CrossEntropySampler,
    "bayes": BayesSampler,
}
