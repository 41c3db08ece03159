//! Real training data: fetching the spoken-to-signed fingerspelling lexicon, building a spelled
//! corpus split by word, and importing Progressive Transformers data. The result is a
//! [`crate::dataset::Dataset`] directory.

pub mod build;
pub mod fetch;
pub mod lexicon;
pub mod motion;
pub mod pt;
