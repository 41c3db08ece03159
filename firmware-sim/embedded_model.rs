// The model file both firmware builds (this crate and freestanding/) embed, as an expression for
// `include!`: the bundled default model (models/README.md says how it was trained and converted).
// The one place to change what they carry; the path is relative to this file.
include_bytes!("../models/default.stgt")
