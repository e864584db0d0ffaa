"""Pictures of tracked sequences: D(t) trajectories (Fig. 11) and videos of the tracked points (Fig. 12)."""
