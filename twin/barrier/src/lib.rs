//! Safety barrier certificates (placeholder: see issue 3).
