"""Study S1: a two-link flexible arm tracking a chaotic reference under composite dynamic
surface / fast control (SEEDS.md S1): plant set-up, sampled actuation, runner."""
