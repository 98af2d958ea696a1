"""Runners of the general scenario kinds (above the file format of :mod:`flexdyn.scenario`,
below the studies): importing this package registers ``arm``, ``assembly``, ``flexarm``,
``hub-spinup``, ``object-space`` and ``smart-beam`` with
:func:`flexdyn.scenario.runner.register_runner`."""

import flexdyn.runners.arm  # noqa: F401  (kind "arm")
import flexdyn.runners.assembly  # noqa: F401  (kind "assembly")
import flexdyn.runners.flexarm  # noqa: F401  (kind "flexarm")
import flexdyn.runners.hub  # noqa: F401  (kind "hub-spinup")
import flexdyn.runners.object_space  # noqa: F401  (kind "object-space")
import flexdyn.runners.smart_beam  # noqa: F401  (kind "smart-beam")
