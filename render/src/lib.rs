//! Scenes and forward light transport (not implemented yet: see issue 4).
