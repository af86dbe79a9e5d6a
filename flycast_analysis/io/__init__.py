"""File formats: Motive CSV in, synthetic Motive CSV out, robot trajectories, Parquet."""
