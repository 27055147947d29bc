//! The integration tests, one module per area, in one binary: one link of the crate instead
//! of one per file (issue 24). Benchmarks are in tests/bench (feature `bench`).

#[path = "../support/mod.rs"]
mod support;

mod cli_discretize;
mod cli_op4;
mod cli_plots;
mod cli_realize;
mod cli_reduce;
mod cli_simulate;
mod container;
mod docs_pages;
mod engine_common_poles;
mod engine_discretize;
mod engine_flutter;
mod engine_flutter_possio;
mod engine_hinf;
mod engine_lags;
mod engine_lpv;
mod engine_minimal_states;
mod engine_parametric;
mod engine_physical_beam;
mod engine_reduction;
mod engine_reference;
mod engine_robustness;
mod engine_simulate;
mod engine_subspace;
mod fleet_postgres;
mod http_aeroelastic;
mod http_auth;
mod http_bad_input;
mod http_concurrency;
mod http_contract;
mod http_discretize;
mod http_export;
mod http_faults;
mod http_flutter;
mod http_hardening;
mod http_imposed_flutter;
mod http_isolation;
mod http_job_stage;
mod http_op4;
mod http_openapi;
mod http_parametric;
mod http_plots;
mod http_reduce;
mod http_resources;
mod http_walkthrough;
mod op4_nastran_layout;
mod op4_read;
mod reference_copies;
