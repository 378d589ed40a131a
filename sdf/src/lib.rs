//! Implicit surfaces as geometry (being built: see issue 3).
