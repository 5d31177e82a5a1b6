//! hwbridge (placeholder: see issue 9).
