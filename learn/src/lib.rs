//! Certified contracting neural vector fields learned from demonstrations.
