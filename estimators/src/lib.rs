//! Derivative estimators: interior and boundary terms (not implemented yet: see issues 5-7).
