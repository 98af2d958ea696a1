"""Study S4: a two-link flexible arm modelled by assumed modes and FEM (SEEDS.md S4), run on the
project's documented arm ``urdf/two_link_flexible.urdf`` (the thesis gives no parameter values)."""
