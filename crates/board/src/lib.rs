//! carve-board (placeholder).
