"""Physics-based imitation of released interactions in MuJoCo (CPU): a humanoid built from the
body model and a clip's shape, the object as a free body, a reference converter from release
shards, and PD / sampling-MPC trackers with the imitation metrics."""
