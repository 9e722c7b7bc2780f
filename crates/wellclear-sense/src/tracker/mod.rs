//! The multi-target tracker.
