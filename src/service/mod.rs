//! The HTTP service: `aerorom serve` (API.md) on axum and tokio, an embedded store, a job
//! queue run by a pool of workers, and a cache of model instances.

pub mod app;
pub mod auth;
pub mod cache;
pub mod compute;
pub mod docs;
pub mod engine;
pub mod error;
pub mod extract;
pub mod gate;
pub mod guards;
pub mod handlers;
pub mod jobs;
pub mod listener;
pub mod metrics;
pub mod openapi;
pub mod option_docs;
pub mod schema;
pub mod single_flight;
pub mod store;
pub mod test_hooks;

use std::io::Write as _;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use crate::config::{Config, LogConfig, LogFormat};
use app::AppState;
use cache::Cache;
use jobs::JobSystem;

/// The pretty-printed OpenAPI 3.1 document.
pub fn openapi_json() -> String {
    openapi::document()
}

/// Runs the service until SIGTERM or SIGINT. Prints `listening on ADDR` as the first line of
/// standard output once the socket is bound (port 0 picks a free port); logs go to stderr.
pub fn serve(config: Option<PathBuf>) -> Result<(), String> {
    let config = Config::load(config.as_deref())?;
    init_logging(&config.log);
    let tokens = auth::Tokens::from_config(&config.auth)?;
    auth::startup::announce(&config, &tokens);
    auth::startup::check(&config, &tokens)?;
    // Cores are shared out by the service's own bounds (jobs.workers × jobs.threads_per_job,
    // compute.threads), not by faer spreading each factorization over every core.
    crate::numerics::threads::sequential_kernels();
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .thread_name("aerorom-rt")
        .build()
        .map_err(|e| format!("cannot start the runtime: {e}"))?;
    let result = runtime.block_on(run(config, Arc::new(tokens)));
    // Blocking-pool work still running belongs to requests nobody waits for any more.
    runtime.shutdown_timeout(Duration::from_secs(1));
    result
}

fn init_logging(log: &LogConfig) {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .or_else(|_| tracing_subscriber::EnvFilter::try_new(&log.filter))
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr);
    let _ = match log.format {
        LogFormat::Json => builder.json().with_current_span(true).try_init(),
        LogFormat::Text => builder.with_ansi(false).try_init(),
    };
}

async fn run(config: Config, tokens: Arc<auth::Tokens>) -> Result<(), String> {
    let config = Arc::new(config);
    let store = store::open_with(
        &config.store.database_url,
        config.store.max_connections,
        Duration::from_secs_f64(config.store.acquire_timeout_seconds),
    )
    .await
    .map_err(|e| e.to_string())?;
    let jobs = JobSystem::new(store.clone(), config.jobs.clone());
    let listener = tokio::net::TcpListener::bind(&config.server.listen)
        .await
        .map_err(|e| format!("cannot listen on {}: {e}", config.server.listen))?;
    let addr = listener.local_addr().map_err(|e| e.to_string())?;
    announce(addr);
    let workers = jobs.start();
    let cache = Arc::new(Cache::new(
        config.cache.capacity,
        config.cache.capacity_bytes,
    ));
    if let Some(events) = store.subscribe() {
        tokio::spawn(relay_events(events, jobs.clone(), cache.clone()));
    }
    let state = AppState::new(app::Shared {
        config: config.clone(),
        store,
        jobs: jobs.clone(),
        cache,
        metrics: Arc::default(),
        openapi: Arc::new(openapi::document()),
        parsing: Arc::new(gate::ParseGate::new(&config.limits)),
        auth: tokens,
        compute: Arc::new(compute::ComputePool::new(config.compute.pool_threads())),
        flights: Arc::default(),
        allowed_hosts: Arc::new(guards::host::AllowedHosts::from_config(
            &config.server.allowed_hosts,
            auth::startup::is_loopback(&config.server.listen),
        )),
    });
    let grace = Duration::from_secs_f64(config.server.shutdown_grace_seconds);
    let listen_on = Duration::from_secs_f64(config.server.drain_seconds);
    tracing::info!(
        %addr,
        workers = config.jobs.workers,
        compute_threads = state.compute.threads(),
        instance = jobs.instance(),
        "serving"
    );
    let limits = listener::ConnectionLimits {
        header_timeout: Duration::from_secs_f64(config.server.header_timeout_seconds),
        max_connections: config.server.max_connections,
        close_grace: Duration::from_secs_f64(config.server.request_timeout_seconds),
    };
    listener::serve(
        listener,
        app::router(state),
        limits,
        drain(jobs.clone(), workers, grace, listen_on),
    )
    .await;
    tracing::info!("stopped");
    Ok(())
}

/// What the other instances tell this one through the store: queued jobs wake a worker,
/// deleted models leave the cache; after a gap in the notifications, everything cached is
/// dropped and every idle worker looks at the queue.
async fn relay_events(
    mut events: tokio::sync::broadcast::Receiver<store::StoreEvent>,
    jobs: Arc<JobSystem>,
    cache: Arc<Cache<engine::Instance>>,
) {
    use tokio::sync::broadcast::error::RecvError;
    loop {
        match events.recv().await {
            Ok(store::StoreEvent::JobQueued) => jobs.job_queued(),
            Ok(store::StoreEvent::ModelDeleted(id)) => cache.remove_model(&id),
            Ok(store::StoreEvent::Resync) | Err(RecvError::Lagged(_)) => {
                cache.clear();
                jobs.wake_all();
            }
            Err(RecvError::Closed) => return,
        }
    }
}

/// Resolves once the instance has drained after SIGTERM or SIGINT: the workers stop
/// claiming and /readyz answers 503 at once (so a load balancer stops sending traffic), while
/// the listener keeps serving; running jobs finish within the grace period or give their
/// leases back, and the listener serves for `listen_on` at least, so that health checks see
/// the 503 before the port closes. Then the server stops accepting and finishes the requests
/// in flight.
async fn drain(
    jobs: Arc<JobSystem>,
    workers: Vec<tokio::task::JoinHandle<()>>,
    grace: Duration,
    listen_on: Duration,
) {
    shutdown_signal().await;
    let listening = tokio::time::sleep(listen_on);
    tracing::info!(
        grace_seconds = grace.as_secs_f64(),
        "shutting down: not ready, draining jobs"
    );
    jobs.begin_shutdown(grace);
    // The extra seconds cover the last heartbeat and store write.
    let all = futures_join(workers);
    if tokio::time::timeout(grace + Duration::from_secs(5), all)
        .await
        .is_err()
    {
        tracing::warn!("workers did not stop in time");
    }
    tracing::info!("jobs drained");
    listening.await;
    tracing::info!("closing the listener");
}

fn announce(addr: std::net::SocketAddr) {
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "listening on {addr}");
    let _ = out.flush();
}

async fn futures_join(handles: Vec<tokio::task::JoinHandle<()>>) {
    for h in handles {
        let _ = h.await;
    }
}

/// Resolves on SIGTERM or SIGINT.
async fn shutdown_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {}
        _ = term => {}
    }
}
