//! The `carve` command-line tool (placeholder).
fn main() {}
