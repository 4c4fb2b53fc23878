"""Inverses of the small matrices of the hot path, in closed form.

NumPy's ``linalg`` routines cost ~15 µs per call on 2 x 2 and 3 x 3 matrices (LAPACK
dispatch and checks); the closed forms here cost ~1-2 µs. Larger matrices go to NumPy.
"""

from __future__ import annotations

import numpy as np

__all__ = ["small_inverse"]


def small_inverse(a: np.ndarray) -> np.ndarray:
    """a⁻¹ of a square matrix: the adjugate formula for 2 x 2 and 3 x 3, NumPy otherwise.

    Raises:
        numpy.linalg.LinAlgError: if a is singular.
    """
    n = a.shape[0]
    if n == 2:
        (p, q), (r, s) = a.tolist()
        det = p * s - q * r
        if det == 0.0:
            raise np.linalg.LinAlgError("singular matrix")
        return np.array(((s / det, -q / det), (-r / det, p / det)))
    if n == 3:
        (a0, a1, a2), (b0, b1, b2), (c0, c1, c2) = a.tolist()
        m0, m1, m2 = b1 * c2 - b2 * c1, b2 * c0 - b0 * c2, b0 * c1 - b1 * c0  # cofactors of the first row
        det = a0 * m0 + a1 * m1 + a2 * m2
        if det == 0.0:
            raise np.linalg.LinAlgError("singular matrix")
        d = 1.0 / det
        return np.array((m0 * d, (a2 * c1 - a1 * c2) * d, (a1 * b2 - a2 * b1) * d,
                         m1 * d, (a0 * c2 - a2 * c0) * d, (a2 * b0 - a0 * b2) * d,
                         m2 * d, (a1 * c0 - a0 * c1) * d, (a0 * b1 - a1 * b0) * d)).reshape(3, 3)
    return np.linalg.inv(a)
