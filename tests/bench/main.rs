//! Speed figures of the service on loopback, out of `cargo test` (issue 24):
//!   cargo test --release --features bench --test bench -- --ignored --nocapture --test-threads 1

#[path = "../support/mod.rs"]
mod support;

mod auth_bench;
mod fleet_bench;
mod http_load;
