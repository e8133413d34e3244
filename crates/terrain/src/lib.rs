//! carve-terrain (placeholder).
