"""The studies, clients of the library: one package per study (runner, plant set-up, constants,
plots, study-only laws). Importing this package registers their scenario kinds."""

import flexdyn.studies.s0.runner  # noqa: F401  (kind "s0-study")
import flexdyn.studies.s1.runner  # noqa: F401  (kind "s1-study")
import flexdyn.studies.s2.runner  # noqa: F401  (kind "s2-study")
import flexdyn.studies.s3.runner  # noqa: F401  (kind "s3-study")
import flexdyn.studies.s4.runner  # noqa: F401  (kind "s4-study")
