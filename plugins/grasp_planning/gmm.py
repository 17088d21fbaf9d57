"""A small Gaussian mixture (EM in numpy) for the cross-entropy method: fit on the elite grasps, sample.

scikit-learn is not a softlab dependency, so this is the part of ``GaussianMixture`` the planner uses:
full covariances, ``reg_covar`` added to their diagonals (facts.md: 0.01), k-means++ seeding from the
generator passed in, EM until the mean log-likelihood changes by less than 1e-4 or ``max_iter`` passes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Mixture:
    weights: np.ndarray  # (k,)
    means: np.ndarray  # (k, d)
    covs: np.ndarray  # (k, d, d)

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        comp = rng.choice(len(self.weights), size=n, p=self.weights)
        L = np.linalg.cholesky(self.covs)
        z = rng.standard_normal((n, self.means.shape[1]))
        return self.means[comp] + np.einsum("nij,nj->ni", L[comp], z)


def _log_gauss(X: np.ndarray, means: np.ndarray, covs: np.ndarray) -> np.ndarray:
    """log N(x_i; μ_k, Σ_k), shape (n, k)."""
    d = X.shape[1]
    L = np.linalg.cholesky(covs)  # (k, d, d)
    diff = X[None, :, :] - means[:, None, :]  # (k, n, d)
    sol = np.linalg.solve(L, diff.transpose(0, 2, 1))  # (k, d, n)
    maha = np.sum(sol**2, axis=1)  # (k, n)
    logdet = 2.0 * np.sum(np.log(np.diagonal(L, axis1=1, axis2=2)), axis=1)
    return (-0.5 * (maha + logdet[:, None] + d * np.log(2 * np.pi))).T


def fit(X: np.ndarray, k: int, rng: np.random.Generator, *, reg_covar: float = 0.01, max_iter: int = 100,
        tol: float = 1e-4) -> Mixture:
    """Fit a ``k``-component mixture to the rows of ``X`` (n, d)."""
    X = np.asarray(X, float)
    n, d = X.shape
    k = max(1, min(int(k), n))
    # k-means++ seeding
    centres = [X[rng.integers(n)]]
    for _ in range(1, k):
        d2 = np.min(((X[:, None, :] - np.asarray(centres)[None]) ** 2).sum(-1), axis=1)
        p = d2 / d2.sum() if d2.sum() > 0 else np.full(n, 1.0 / n)
        centres.append(X[rng.choice(n, p=p)])
    means = np.asarray(centres)
    resp = np.zeros((n, k))
    resp[np.arange(n), np.argmin(((X[:, None, :] - means[None]) ** 2).sum(-1), axis=1)] = 1.0
    prev = -np.inf
    for _ in range(max_iter):
        nk = resp.sum(axis=0) + 10 * np.finfo(float).eps
        weights = nk / n
        means = resp.T @ X / nk[:, None]
        diff = X[None, :, :] - means[:, None, :]
        covs = np.einsum("kn,kni,knj->kij", resp.T, diff, diff) / nk[:, None, None] + reg_covar * np.eye(d)
        logp = _log_gauss(X, means, covs) + np.log(weights)[None, :]
        top = logp.max(axis=1, keepdims=True)
        lse = top + np.log(np.exp(logp - top).sum(axis=1, keepdims=True))
        resp = np.exp(logp - lse)
        ll = float(lse.mean())
        if abs(ll - prev) < tol:
            break
        prev = ll
    return Mixture(weights / weights.sum(), means, covs)
