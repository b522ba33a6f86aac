//! Analysis of results: what a case computes from the solvers' state to report it. Depends on
//! the solver crates only (no command line, no output formats).
//!
//! | module | what it does |
//! |---|---|
//! | [`raceway`] | the raceway cavity and its penetration from the inlet; the particles in front of the inlet |
//!
//! Its errors are [`crate::core::CoreError`]s naming the value that was refused.

pub mod raceway;
