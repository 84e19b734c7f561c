//! The actor role: steps per-task environments under π_h (decoded by π_l) or π_imp and publishes trajectories (actor-learner issue onward).
