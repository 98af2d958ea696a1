"""Imports every scenario runner so that each registers its ``scenario.kind`` and its tables.

The runners import :mod:`flexdyn.scenario.runner` (the registry); the registry does not import
them (that would be circular), so whoever loads scenarios imports this module first
(:func:`flexdyn.scenario.loader.load_scenario` does).
"""

import flexdyn.scenario.assembly_runner  # noqa: F401  (kind "assembly")
import flexdyn.scenario.flexarm_runner  # noqa: F401  (kind "flexarm")
import flexdyn.scenario.hub_runner  # noqa: F401  (kind "hub-spinup")
import flexdyn.scenario.object_space_runner  # noqa: F401  (kind "object-space")
import flexdyn.scenario.runner  # noqa: F401  (kind "arm")
import flexdyn.scenario.s0_runner  # noqa: F401  (kind "s0-study")
import flexdyn.scenario.s1_runner  # noqa: F401  (kind "s1-study")
import flexdyn.scenario.s3_runner  # noqa: F401  (kind "s3-study")
import flexdyn.scenario.smart_runner  # noqa: F401  (kind "smart-beam")
