//! The burn modules every role shares: skill encoder q, decoder π_l, prior p, π_h and Q_h, the Set Transformer task encoder, π_imp, RND and the reward model (skills issue onward).
