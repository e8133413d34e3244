//! Project tasks: `cargo xtask bench`, later `calibrate` and `validate`.
fn main() {}
