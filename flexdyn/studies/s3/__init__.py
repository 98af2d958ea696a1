"""Study S3: adaptive object-space control of two arms carrying a beam without velocity
feedback (SEEDS.md S3): runner and plant set-up."""
