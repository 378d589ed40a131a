//! Cross-crate tests live in `tests/tests/`; this library only holds shared test helpers.
