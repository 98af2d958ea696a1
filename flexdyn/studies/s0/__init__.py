"""Study S0: two planar 3R arms carrying a flexible beam (composite object-space computed
torque + vibration feedback; SEEDS.md S0). Its layout and beam numbers are written once, in the
base scenario file ``flexdyn/scenarios/_s0-system.toml``, which :mod:`flexdyn.studies.s0.model`
reads."""
