"""The S3 study's plant numbers: S3's initial parameter estimates for the object-space
regressor of :mod:`flexdyn.assembly.regressor` (the plant itself is S0's, see
:func:`flexdyn.studies.s0.model.s0_model` and the base scenario file ``_s0-system.toml``)."""

from __future__ import annotations

import numpy as np

from flexdyn.assembly.regressor import ObjectRegressor
from flexdyn.errors import ShapeError

__all__ = ["S3_INITIAL_ESTIMATE", "s3_initial_estimate"]

S3_INITIAL_ESTIMATE = (0.11, 0.06, 6e-3, 6e-3, 0.11, 0.02, 0.073, 0.044, 0.16,
                       0.11, 0.06, 6e-3, 6e-3, 0.11, 0.02, 0.073, 0.044, 0.16,
                       0.16, 0.01)
"""S3's twenty initial estimates in S3's printed order (S3 names none of them)."""


def s3_initial_estimate(reg: ObjectRegressor) -> np.ndarray:
    """S3's twenty initial estimates (:data:`S3_INITIAL_ESTIMATE`) as a base-parameter vector
    (20,) in the order of :attr:`~flexdyn.assembly.regressor.ObjectRegressor.names`.

    Mapping (S3 prints the numbers without names; this project's reading): the nine numbers of
    each arm are read LINK BY LINK, (ZZR_1, MXR_1, MYR_1, ZZR_2, MXR_2, MYR_2, ZZR_3, MXR_3,
    MYR_3) = (0.11, 0.06, 6e-3, 6e-3, 0.11, 0.02, 0.073, 0.044, 0.16), the same for both arms
    (identical arms in S3), then the object (m, I) = (0.16, 0.01): 0.01 kg m^2 is of the size of
    m L^2 / 12 of S0's beam (0.0115 kg m^2), 0.16 the mass estimate. Since S3's order and this
    vector coincide index by index, the mapping is the identity permutation. The true values for
    S0's arms (ZZR_1, MXR_1, ... ~ 0.141, 0.557, 0, 0.038, 0.176, 0, 6.3e-4, 8.5e-3, 0) differ
    from these estimates by about their own size
    (:func:`~flexdyn.assembly.regressor.param_error_rel` = 0.84; the type-grouped reading
    (ZZR_1..3, MXR_1..3, MYR_1..3) would give 0.90): the adaptive law starts far from the
    truth, as in S3.
    """
    if not isinstance(reg, ObjectRegressor):
        raise ShapeError(f"reg: expected an ObjectRegressor, got {type(reg).__name__}",
                         name="reg", expected="ObjectRegressor", got=type(reg).__name__)
    return np.array(S3_INITIAL_ESTIMATE, dtype=np.float64)
