"""Study S2: a two-link flexible manipulator on an orbiting platform (SEEDS.md S2)."""
