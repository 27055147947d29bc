//! Behaviour every `Store` implementation must show, written against the trait only so a
//! PostgreSQL store can run the same checks.

use std::sync::Arc;

use chrono::{DateTime, Duration, Utc};
use serde_json::json;

use super::*;

fn at(seconds: i64) -> DateTime<Utc> {
    parse_timestamp("2026-01-01T00:00:00.000000Z").unwrap() + Duration::seconds(seconds)
}

fn dataset(id: &str, t: i64) -> DatasetRecord {
    DatasetRecord {
        id: id.into(),
        name: format!("dataset {id}"),
        description: None,
        n_inputs: 1,
        n_outputs: 2,
        n_frequencies: 3,
        frequency_unit: "hz".into(),
        parameter: Some("mach".into()),
        mach: Some(vec![0.1, 0.5]),
        size_bytes: 9,
        created_at: at(t),
    }
}

fn job(id: &str, dataset_id: &str, t: i64) -> NewJob {
    NewJob {
        id: id.into(),
        kind: "realize".into(),
        input: JobInput::Dataset(dataset_id.into()),
        request_options: json!({"tolerance": 1e-6}),
        resolved_options: json!({"tolerance": 1e-6, "method": "loewner"}),
        created_at: at(t),
    }
}

fn model(id: &str) -> ModelRecord {
    ModelRecord {
        id: id.into(),
        name: "m".into(),
        kind: "parametric".into(),
        time: "continuous".into(),
        sampling_time: None,
        frequency_unit: "reduced".into(),
        form: "ode".into(),
        order: 4,
        n_inputs: 1,
        n_outputs: 2,
        mach_range: Some([0.1, 0.5]),
        source: Some(json!({"job_id": "j"})),
        quality: None,
        created_at: at(100),
    }
}

fn page(limit: u32, after: Option<Cursor>) -> PageRequest {
    PageRequest { limit, after }
}

pub async fn datasets_and_paging(store: Arc<dyn Store>) {
    for (i, id) in ["a", "b", "c"].iter().enumerate() {
        store
            .insert_dataset(&dataset(id, i as i64), "{\"x\":1}")
            .await
            .unwrap();
    }
    let got = store.get_dataset("b").await.unwrap().unwrap();
    assert_eq!(
        (got.mach.clone(), got.created_at),
        (Some(vec![0.1, 0.5]), at(1))
    );
    assert_eq!(
        store.get_dataset_body("b").await.unwrap().as_deref(),
        Some("{\"x\":1}")
    );
    assert!(store.get_dataset("zz").await.unwrap().is_none());

    let first = store.list_datasets(&page(2, None)).await.unwrap();
    assert_eq!(
        first.iter().map(|d| d.id.as_str()).collect::<Vec<_>>(),
        ["c", "b"]
    );
    let cursor = Cursor {
        created_at: first[1].created_at,
        id: first[1].id.clone(),
    };
    let rest = store.list_datasets(&page(2, Some(cursor))).await.unwrap();
    assert_eq!(
        rest.iter().map(|d| d.id.as_str()).collect::<Vec<_>>(),
        ["a"]
    );

    // A duplicate id is refused whole.
    assert!(store.insert_dataset(&dataset("a", 9), "{}").await.is_err());
    assert_eq!(
        store.get_dataset("a").await.unwrap().unwrap().created_at,
        at(0)
    );

    assert_eq!(
        store.delete_dataset("a").await.unwrap(),
        DeleteOutcome::Deleted
    );
    assert_eq!(
        store.delete_dataset("a").await.unwrap(),
        DeleteOutcome::NotFound
    );
}

pub async fn queue_rules(store: Arc<dyn Store>) {
    store.insert_dataset(&dataset("d", 0), "{}").await.unwrap();
    assert!(matches!(
        store.enqueue_job(&job("j1", "d", 1), 2).await.unwrap(),
        EnqueueOutcome::Queued
    ));
    assert!(matches!(
        store.enqueue_job(&job("j2", "d", 2), 2).await.unwrap(),
        EnqueueOutcome::Queued
    ));
    assert!(matches!(
        store.enqueue_job(&job("j3", "d", 3), 2).await.unwrap(),
        EnqueueOutcome::QueueFull
    ));
    assert!(matches!(
        store.enqueue_job(&job("j4", "nope", 4), 9).await.unwrap(),
        EnqueueOutcome::InputMissing
    ));
    assert!(store.get_job("j3").await.unwrap().is_none());
    assert_eq!(
        store.delete_dataset("d").await.unwrap(),
        DeleteOutcome::InUse
    );

    let j = store.get_job("j1").await.unwrap().unwrap();
    assert_eq!(
        (j.status, j.attempts, j.progress),
        (JobStatus::Queued, 0, 0.0)
    );
    assert_eq!(j.request_options, json!({"tolerance": 1e-6}));
    let queued = store
        .list_jobs(Some(JobStatus::Queued), &page(10, None))
        .await
        .unwrap();
    assert_eq!(queued.len(), 2);
    assert!(store
        .list_jobs(Some(JobStatus::Running), &page(10, None))
        .await
        .unwrap()
        .is_empty());
}

/// A reduce or discretize job reads a model: the model must exist, and it cannot be deleted
/// while the job is queued or running.
pub async fn jobs_on_models(store: Arc<dyn Store>) {
    store.insert_model(&model("m"), "{}").await.unwrap();
    let on_model = |id: &str, model_id: &str| NewJob {
        kind: "reduce".into(),
        input: JobInput::Model(model_id.into()),
        ..job(id, "unused", 1)
    };
    assert!(matches!(
        store.enqueue_job(&on_model("r1", "m"), 9).await.unwrap(),
        EnqueueOutcome::Queued
    ));
    assert!(matches!(
        store
            .enqueue_job(&on_model("r2", "missing"), 9)
            .await
            .unwrap(),
        EnqueueOutcome::InputMissing
    ));
    let queued = store.get_job("r1").await.unwrap().unwrap();
    assert_eq!(queued.input_model_id.as_deref(), Some("m"));
    assert_eq!(queued.dataset_id, None);
    assert_eq!(queued.model_id, None);
    assert_eq!(store.delete_model("m").await.unwrap(), DeleteOutcome::InUse);
    assert!(matches!(
        store.cancel_job("r1", at(2)).await.unwrap(),
        CancelOutcome::Cancelled(_)
    ));
    assert_eq!(
        store.delete_model("m").await.unwrap(),
        DeleteOutcome::Deleted
    );
    assert_eq!(
        store.delete_model("m").await.unwrap(),
        DeleteOutcome::NotFound
    );
}

pub async fn claims_leases_and_finishing(store: Arc<dyn Store>) {
    store.insert_dataset(&dataset("d", 0), "{}").await.unwrap();
    store.enqueue_job(&job("old", "d", 1), 9).await.unwrap();
    store.enqueue_job(&job("new", "d", 2), 9).await.unwrap();

    // Oldest first, one attempt per claim, never the same job twice.
    let a = store
        .claim_next_job("w1", at(10), at(20))
        .await
        .unwrap()
        .unwrap();
    let b = store
        .claim_next_job("w2", at(10), at(20))
        .await
        .unwrap()
        .unwrap();
    assert_eq!((a.id.as_str(), b.id.as_str()), ("old", "new"));
    assert_eq!(
        (a.status, a.attempts, a.started_at),
        (JobStatus::Running, 1, Some(at(10)))
    );
    assert!(store
        .claim_next_job("w3", at(10), at(20))
        .await
        .unwrap()
        .is_none());

    // Only the owner renews; a cancel shows up in the heartbeat.
    assert_eq!(
        store.heartbeat("old", "w2", 0.5, at(30)).await.unwrap(),
        Heartbeat::Lost
    );
    let held = store.heartbeat("old", "w1", 0.5, at(30)).await.unwrap();
    assert_eq!(
        held,
        Heartbeat::Held {
            cancel_requested: false
        }
    );
    assert!(matches!(
        store.cancel_job("new", at(11)).await.unwrap(),
        CancelOutcome::Requested(_)
    ));
    let held = store.heartbeat("new", "w2", 0.2, at(30)).await.unwrap();
    assert_eq!(
        held,
        Heartbeat::Held {
            cancel_requested: true
        }
    );

    // Success stores the model with the job, atomically; a non-owner changes nothing.
    let outcome = JobOutcome::Succeeded {
        model: model("m1"),
        body: "{}".into(),
    };
    assert!(!store
        .finish_job("old", "w2", &outcome, at(12))
        .await
        .unwrap());
    assert!(store.get_model("m1").await.unwrap().is_none());
    assert!(store
        .finish_job("old", "w1", &outcome, at(12))
        .await
        .unwrap());
    let done = store.get_job("old").await.unwrap().unwrap();
    assert_eq!(
        (done.status, done.model_id.as_deref(), done.progress),
        (JobStatus::Succeeded, Some("m1"), 1.0)
    );
    assert_eq!(
        store.get_model("m1").await.unwrap().unwrap().mach_range,
        Some([0.1, 0.5])
    );
    assert!(!store
        .finish_job("old", "w1", &outcome, at(13))
        .await
        .unwrap());
    assert!(matches!(
        store.cancel_job("old", at(13)).await.unwrap(),
        CancelOutcome::Finished(_)
    ));

    assert!(store
        .finish_job("new", "w2", &JobOutcome::Cancelled, at(14))
        .await
        .unwrap());
    let counts = store.job_counts().await.unwrap();
    assert!(counts.contains(&("realize".into(), JobStatus::Succeeded, 1)));
    assert!(counts.contains(&("realize".into(), JobStatus::Cancelled, 1)));
    assert_eq!(
        store.delete_model("m1").await.unwrap(),
        DeleteOutcome::Deleted
    );
    assert_eq!(
        store.delete_dataset("d").await.unwrap(),
        DeleteOutcome::Deleted
    );
}

pub async fn expiry_release_and_attempts(store: Arc<dyn Store>) {
    store.insert_dataset(&dataset("d", 0), "{}").await.unwrap();
    store.enqueue_job(&job("j", "d", 1), 9).await.unwrap();
    store.enqueue_job(&job("c", "d", 2), 9).await.unwrap();

    // A lease that ran out goes back to the queue; nothing happens before it runs out.
    store
        .claim_next_job("dead", at(10), at(20))
        .await
        .unwrap()
        .unwrap();
    let r = store.requeue_expired(at(19), 2).await.unwrap();
    assert_eq!((r.requeued, r.failed), (0, 0));
    let r = store.requeue_expired(at(21), 2).await.unwrap();
    assert_eq!((r.requeued, r.failed), (1, 0));
    let j = store.get_job("j").await.unwrap().unwrap();
    assert_eq!((j.status, j.attempts), (JobStatus::Queued, 1));

    // Released by a shutdown: queued again, the interrupted attempt not counted.
    store
        .claim_next_job("w", at(22), at(40))
        .await
        .unwrap()
        .unwrap();
    assert!(store.release_job("j", "w").await.unwrap());
    assert_eq!(store.get_job("j").await.unwrap().unwrap().attempts, 1);

    // The last allowed attempt dies: failed.
    let j = store
        .claim_next_job("dead", at(23), at(30))
        .await
        .unwrap()
        .unwrap();
    assert_eq!((j.id.as_str(), j.attempts), ("j", 2));
    // A dead worker's job with a cancel request ends cancelled.
    store
        .claim_next_job("dead", at(23), at(30))
        .await
        .unwrap()
        .unwrap();
    store.cancel_job("c", at(24)).await.unwrap();
    let r = store.requeue_expired(at(31), 2).await.unwrap();
    assert_eq!(r.failed, 1);
    let j = store.get_job("j").await.unwrap().unwrap();
    assert_eq!(j.status, JobStatus::Failed);
    assert_eq!(
        j.error.map(|e| e.title).as_deref(),
        Some("attempts exhausted")
    );
    assert_eq!(
        store.get_job("c").await.unwrap().unwrap().status,
        JobStatus::Cancelled
    );

    // A queued job is cancelled at once.
    store.enqueue_job(&job("q", "d", 3), 9).await.unwrap();
    let CancelOutcome::Cancelled(q) = store.cancel_job("q", at(32)).await.unwrap() else {
        panic!("a queued job is cancelled at once");
    };
    assert_eq!(
        (q.status, q.finished_at),
        (JobStatus::Cancelled, Some(at(32)))
    );
    assert!(matches!(
        store.cancel_job("zz", at(32)).await.unwrap(),
        CancelOutcome::NotFound
    ));
}

mod sqlite_store {
    use super::*;

    async fn open() -> (tempfile::TempDir, Arc<dyn Store>) {
        let dir = tempfile::tempdir().unwrap();
        let url = format!(
            "sqlite://{}/sub/dir/store.db?mode=rwc",
            dir.path().display()
        );
        let store = super::super::open(&url, 4).await.unwrap();
        (dir, store)
    }

    #[tokio::test]
    async fn datasets_and_paging() {
        let (_dir, store) = open().await;
        super::datasets_and_paging(store).await;
    }

    #[tokio::test]
    async fn queue_rules() {
        let (_dir, store) = open().await;
        super::queue_rules(store).await;
    }

    #[tokio::test]
    async fn jobs_on_models() {
        let (_dir, store) = open().await;
        super::jobs_on_models(store).await;
    }

    #[tokio::test]
    async fn claims_leases_and_finishing() {
        let (_dir, store) = open().await;
        super::claims_leases_and_finishing(store).await;
    }

    #[tokio::test]
    async fn expiry_release_and_attempts() {
        let (_dir, store) = open().await;
        super::expiry_release_and_attempts(store).await;
    }

    #[tokio::test]
    async fn reopening_migrates_once_and_keeps_data() {
        let dir = tempfile::tempdir().unwrap();
        let url = format!("sqlite://{}/store.db?mode=rwc", dir.path().display());
        let store = super::super::open(&url, 2).await.unwrap();
        store
            .insert_dataset(&dataset("kept", 0), "{}")
            .await
            .unwrap();
        drop(store);
        let store = super::super::open(&url, 2).await.unwrap();
        assert!(store.get_dataset("kept").await.unwrap().is_some());
    }
}
