//! Helpers shared by some test files (not a test target: it is in a folder).

pub mod images;
