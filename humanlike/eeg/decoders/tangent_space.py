"""Riemannian tangent space + logistic regression, with pyriemann (Barachant et al. 2013).

Each window's spatial covariance (OAS shrinkage) is a point on the manifold of symmetric
positive-definite matrices; it is mapped to the tangent space at a reference point of the
training covariances and classified there by an L2-regularised logistic regression. The
reference is the log-Euclidean mean (a closed-form approximation of the Riemannian mean; at 64
channels pyriemann's iterative Riemannian mean took 30x longer to fit here), and the map is the
Riemannian log map ``upper(logm(P C P))`` with ``P`` the reference's inverse square root.
pyriemann 0.12 installs from PyPI without compiled parts of its own, so it is used for the
fit rather than a copy of its code.

Prediction does not go through pyriemann's pipeline: pyriemann recomputes ``P`` (one 64 x 64
eigendecomposition) for every call, which doubles the cost of one window. ``P``, the triangle
weights and the regression's coefficients are taken from the fitted pipeline once, and
:meth:`TangentSpaceLR.predict_proba` does one eigendecomposition per window (equal to the
pipeline's output to 1e-9, tested).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from humanlike.eeg.decoders.base import Decoder

__all__ = ["TangentSpaceLR"]


class TangentSpaceLR(Decoder):
    """OAS covariances -> tangent space (log-Euclidean reference) -> logistic regression.

    Args:
        C: Inverse regularisation strength of the logistic regression.
    """

    name = "tangent_space"

    def __init__(self, C: float = 1.0) -> None:
        super().__init__()
        self.C = float(C)

    def _fit(self, X: NDArray, y: NDArray[np.int64]) -> None:
        from pyriemann.estimation import Covariances
        from pyriemann.tangentspace import TangentSpace
        from sklearn.linear_model import LogisticRegression
        from sklearn.pipeline import make_pipeline

        self.pipeline_ = make_pipeline(
            Covariances(estimator="oas"),
            TangentSpace(metric={"mean": "logeuclid", "map": "riemann"}),
            LogisticRegression(C=self.C, max_iter=2000),
        )
        self.pipeline_.fit(X.astype(np.float64), y)
        ref = self.pipeline_[1].reference_
        w, U = np.linalg.eigh(ref)
        self.whitening_ = (U / np.sqrt(w)) @ U.T  # ref^(-1/2)
        n = ref.shape[0]
        self.triu_ = np.triu_indices(n)
        self.weights_ = np.where(self.triu_[0] == self.triu_[1], 1.0, math.sqrt(2.0))
        lr = self.pipeline_[2]
        self.coef_ = lr.coef_[0].astype(np.float64)
        self.intercept_ = float(lr.intercept_[0])
        self.sign_ = 1.0 if int(lr.classes_[1]) == 1 else -1.0

    def tangent_vectors(self, X: NDArray) -> NDArray[np.float64]:
        """Tangent vectors ``(n, c (c + 1) / 2)`` of windows ``(n, c, n_samples)``."""
        C = self.pipeline_[0].transform(np.asarray(X, dtype=np.float64))
        P = self.whitening_
        M = P @ C @ P
        w, U = np.linalg.eigh(M)
        L = (U * np.log(w)[:, None, :]) @ np.swapaxes(U, 1, 2)
        return L[:, self.triu_[0], self.triu_[1]] * self.weights_

    def _predict_proba(self, X: NDArray) -> NDArray:
        z = self.sign_ * (self.tangent_vectors(X) @ self.coef_ + self.intercept_)
        p1 = 1.0 / (1.0 + np.exp(-z))
        return np.column_stack([1.0 - p1, p1])
