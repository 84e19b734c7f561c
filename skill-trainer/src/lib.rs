//! The skill-trainer role: SPiRL skill pre-training, prioritised refinement on offline and online data, periodic skill broadcast (skills issue onward).
