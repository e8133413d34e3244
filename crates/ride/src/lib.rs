//! carve-ride (placeholder).
