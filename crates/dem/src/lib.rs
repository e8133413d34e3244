//! carve-dem (placeholder).
