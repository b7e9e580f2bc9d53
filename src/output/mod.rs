//! Run outputs: trajectories (TUM), map files, the map picture and metrics.
