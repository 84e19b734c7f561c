//! The learner role: per-task buffers, KL-regularised SAC, task encoder, π_imp with RND, reward model, the iteration clock and checkpoints (actor-learner issue onward).
