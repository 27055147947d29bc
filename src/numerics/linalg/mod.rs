//! Dense building blocks written once and shared by every method family: singular subspaces,
//! eigenvalues, least squares and linear solves, a reproducible random generator.

pub mod eigen;
pub mod jacobi;
pub mod qr;
pub mod rng;
pub mod solve;
pub mod svd;
