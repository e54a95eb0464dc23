"""CSP + LDA: common spatial patterns (MNE-Python) and linear discriminant analysis (sklearn).

The classical baseline of motor-imagery decoding (Ramoser et al. 2000; Blankertz et al. 2008):
six spatial filters that maximise the variance ratio of the two classes, their log-variance as
features, and a shrinkage LDA.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from humanlike.eeg.decoders.base import Decoder
from humanlike.eeg.exceptions import DecoderError

__all__ = ["CSPLDA"]


class CSPLDA(Decoder):
    """CSP (``n_components`` filters, Ledoit-Wolf regularised covariances) + shrinkage LDA.

    Args:
        n_components: Number of CSP filters.
    """

    name = "csp_lda"

    def __init__(self, n_components: int = 6) -> None:
        super().__init__()
        self.n_components = int(n_components)

    def _fit(self, X: NDArray, y: NDArray[np.int64]) -> None:
        counts = np.bincount(y, minlength=2)
        if counts.min() < 2:  # sklearn's LDA: "The number of samples must be more than ..."
            raise DecoderError(
                f"{self.name}: expected at least 2 windows of each class to fit, got "
                f"{counts[0]} of class 0 and {counts[1]} of class 1"
            )
        import mne
        from mne.decoding import CSP
        from sklearn.discriminant_analysis import LinearDiscriminantAnalysis
        from sklearn.pipeline import make_pipeline

        csp = CSP(n_components=self.n_components, reg="ledoit_wolf", log=True)
        lda = LinearDiscriminantAnalysis(solver="lsqr", shrinkage="auto")
        self.pipeline_ = make_pipeline(csp, lda)
        with mne.utils.use_log_level("error"):
            self.pipeline_.fit(X.astype(np.float64), y)

    def _predict_proba(self, X: NDArray) -> NDArray:
        return self.pipeline_.predict_proba(X.astype(np.float64))
