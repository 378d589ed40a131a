//! Tape-based reverse-mode automatic differentiation.
