//! Back-translation: a pose sequence read back into letters by a recogniser that never saw a
//! model's output, and the scores of what it reads against what was meant (issue 12).
//!
//! - [`recogniser`]: the PyTorch trainer's CTC letter recogniser (`train/stgt_train/recognise.py`),
//!   read from its checkpoint directory and run in candle, the same function as PyTorch on one
//!   sequence;
//! - [`metrics`]: letter error rate, corpus BLEU-1..4 and ROUGE-L, the definitions of
//!   `train/stgt_train/metrics.py`.
//!
//! `host-tools eval --backtranslate` uses both; it refuses to judge words the recogniser was
//! trained on.

pub mod metrics;
pub mod recogniser;

pub use metrics::Scores;
pub use recogniser::Recogniser;
