//! Dense building blocks written once and shared by every method family: singular subspaces,
//! eigenvalues and their condition numbers, balancing, the matrix exponential, real Schur
//! forms and their reordering, Sylvester and Lyapunov solvers, the resolvent integrals of
//! frequency-limited Gramians (a matrix logarithm), least squares and linear solves, the linear
//! assignment problem, a reproducible random generator.

pub mod assignment;
pub mod balance;
pub mod eigen;
pub mod eigenvalue_condition;
pub mod expm;
pub mod jacobi;
pub mod lyapunov;
pub mod matrix_log;
pub mod qr;
pub mod rng;
pub mod schur;
pub mod sign_function;
pub mod solve;
pub mod svd;
pub mod sylvester;
