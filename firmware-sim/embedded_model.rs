// The model file both firmware builds (this crate and freestanding/) embed, as an expression for
// `include!`. The one place to change what they carry.
//
// Today: the sample model (`stgt_weights::ModelFile::sample()`, 5 joints, 4 tensors of every dtype) that
// each crate's build.rs writes into its OUT_DIR, because no trained model is bundled yet. To ship the
// bundled default model instead, replace the line below with
//     include_bytes!("../models/default.stgt")
// (the path is relative to this file); the build scripts' sample writing then becomes dead and can go.
include_bytes!(concat!(env!("OUT_DIR"), "/sample-model.stgt"))
