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
        tenant: T.into(),
        owner: "o1".into(),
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
        tenant: T.into(),
        owner: "o1".into(),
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
        tenant: T.into(),
        owner: "o1".into(),
    }
}

/// The tenant of every record the single-tenant checks make.
const T: &str = "t1";

/// The queue limit alone, as before tenants.
fn lim(queue_length: u64) -> EnqueueLimits {
    EnqueueLimits {
        queue_length,
        owner_active: None,
    }
}

fn page(limit: u32, after: Option<Cursor>) -> PageRequest {
    PageRequest { limit, after }
}

/// At most `max_attempts` claims; retries wait between `seconds / 2` and `seconds`.
fn policy(max_attempts: u32, seconds: f64) -> RetryPolicy {
    RetryPolicy {
        max_attempts,
        backoff_base: std::time::Duration::from_secs_f64(seconds),
        backoff_max: std::time::Duration::from_secs_f64(seconds),
    }
}

fn millis(t: i64) -> DateTime<Utc> {
    at(0) + Duration::milliseconds(t)
}

pub async fn datasets_and_paging(store: Arc<dyn Store>) {
    for (i, id) in ["a", "b", "c"].iter().enumerate() {
        store
            .insert_dataset(&dataset(id, i as i64), "{\"x\":1}")
            .await
            .unwrap();
    }
    let got = store.get_dataset(T, "b").await.unwrap().unwrap();
    assert_eq!(
        (got.mach.clone(), got.created_at),
        (Some(vec![0.1, 0.5]), at(1))
    );
    assert_eq!(
        store.get_dataset_body(T, "b").await.unwrap().as_deref(),
        Some("{\"x\":1}")
    );
    assert!(store.get_dataset(T, "zz").await.unwrap().is_none());

    let first = store.list_datasets(T, &page(2, None)).await.unwrap();
    assert_eq!(
        first.iter().map(|d| d.id.as_str()).collect::<Vec<_>>(),
        ["c", "b"]
    );
    let cursor = Cursor {
        created_at: first[1].created_at,
        id: first[1].id.clone(),
    };
    let rest = store
        .list_datasets(T, &page(2, Some(cursor)))
        .await
        .unwrap();
    assert_eq!(
        rest.iter().map(|d| d.id.as_str()).collect::<Vec<_>>(),
        ["a"]
    );

    // A duplicate id is refused whole.
    assert!(store.insert_dataset(&dataset("a", 9), "{}").await.is_err());
    assert_eq!(
        store.get_dataset(T, "a").await.unwrap().unwrap().created_at,
        at(0)
    );

    assert_eq!(
        store.delete_dataset(T, "a", None).await.unwrap(),
        DeleteOutcome::Deleted
    );
    assert_eq!(
        store.delete_dataset(T, "a", None).await.unwrap(),
        DeleteOutcome::NotFound
    );
}

pub async fn queue_rules(store: Arc<dyn Store>) {
    store.insert_dataset(&dataset("d", 0), "{}").await.unwrap();
    assert!(matches!(
        store.enqueue_job(&job("j1", "d", 1), lim(2)).await.unwrap(),
        EnqueueOutcome::Queued
    ));
    assert!(matches!(
        store.enqueue_job(&job("j2", "d", 2), lim(2)).await.unwrap(),
        EnqueueOutcome::Queued
    ));
    assert!(matches!(
        store.enqueue_job(&job("j3", "d", 3), lim(2)).await.unwrap(),
        EnqueueOutcome::QueueFull
    ));
    assert!(matches!(
        store
            .enqueue_job(&job("j4", "nope", 4), lim(9))
            .await
            .unwrap(),
        EnqueueOutcome::InputMissing
    ));
    assert!(store.get_job(T, "j3").await.unwrap().is_none());
    assert_eq!(
        store.delete_dataset(T, "d", None).await.unwrap(),
        DeleteOutcome::InUse
    );

    let j = store.get_job(T, "j1").await.unwrap().unwrap();
    assert_eq!(
        (j.status, j.attempts, j.progress),
        (JobStatus::Queued, 0, 0.0)
    );
    assert_eq!(j.request_options, json!({"tolerance": 1e-6}));
    let queued = store
        .list_jobs(T, None, Some(JobStatus::Queued), &page(10, None))
        .await
        .unwrap();
    assert_eq!(queued.len(), 2);
    assert!(store
        .list_jobs(T, None, Some(JobStatus::Running), &page(10, None))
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
        store
            .enqueue_job(&on_model("r1", "m"), lim(9))
            .await
            .unwrap(),
        EnqueueOutcome::Queued
    ));
    assert!(matches!(
        store
            .enqueue_job(&on_model("r2", "missing"), lim(9))
            .await
            .unwrap(),
        EnqueueOutcome::InputMissing
    ));
    let queued = store.get_job(T, "r1").await.unwrap().unwrap();
    assert_eq!(queued.input_model_id.as_deref(), Some("m"));
    assert_eq!(queued.dataset_id, None);
    assert_eq!(queued.model_id, None);
    assert_eq!(
        store.delete_model(T, "m", None).await.unwrap(),
        DeleteOutcome::InUse
    );
    assert!(matches!(
        store.cancel_job(T, "r1", None, at(2)).await.unwrap(),
        CancelOutcome::Cancelled(_)
    ));
    assert_eq!(
        store.delete_model(T, "m", None).await.unwrap(),
        DeleteOutcome::Deleted
    );
    assert_eq!(
        store.delete_model(T, "m", None).await.unwrap(),
        DeleteOutcome::NotFound
    );
}

pub async fn claims_leases_and_finishing(store: Arc<dyn Store>) {
    store.insert_dataset(&dataset("d", 0), "{}").await.unwrap();
    store
        .enqueue_job(&job("old", "d", 1), lim(9))
        .await
        .unwrap();
    store
        .enqueue_job(&job("new", "d", 2), lim(9))
        .await
        .unwrap();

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
        store
            .heartbeat("old", "w2", 0.5, Some("pencil"), at(30))
            .await
            .unwrap(),
        Heartbeat::Lost
    );
    let held = store
        .heartbeat("old", "w1", 0.5, Some("pencil"), at(30))
        .await
        .unwrap();
    assert_eq!(
        held,
        Heartbeat::Held {
            cancel_requested: false
        }
    );
    // the stage the renewal reported is the job's until it ends
    let renewed = store.get_job(T, "old").await.unwrap().unwrap();
    assert_eq!(
        (renewed.progress, renewed.stage.as_deref()),
        (0.5, Some("pencil"))
    );
    assert!(matches!(
        store.cancel_job(T, "new", None, at(11)).await.unwrap(),
        CancelOutcome::Requested(_)
    ));
    let held = store
        .heartbeat("new", "w2", 0.2, None, at(30))
        .await
        .unwrap();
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
    assert!(store.get_model(T, "m1").await.unwrap().is_none());
    assert!(store
        .finish_job("old", "w1", &outcome, at(12))
        .await
        .unwrap());
    let done = store.get_job(T, "old").await.unwrap().unwrap();
    assert_eq!(
        (
            done.status,
            done.model_id.as_deref(),
            done.progress,
            done.stage
        ),
        (JobStatus::Succeeded, Some("m1"), 1.0, None)
    );
    assert_eq!(
        store.get_model(T, "m1").await.unwrap().unwrap().mach_range,
        Some([0.1, 0.5])
    );
    assert!(!store
        .finish_job("old", "w1", &outcome, at(13))
        .await
        .unwrap());
    assert!(matches!(
        store.cancel_job(T, "old", None, at(13)).await.unwrap(),
        CancelOutcome::Finished(_)
    ));

    assert!(store
        .finish_job("new", "w2", &JobOutcome::Cancelled, at(14))
        .await
        .unwrap());
    let counts = store.job_counts().await.unwrap();
    assert!(counts.contains(&("realize".into(), JobStatus::Succeeded, 1)));
    assert!(counts.contains(&("realize".into(), JobStatus::Cancelled, 1)));

    // A failure keeps the problem's field errors, in order; one without keeps none.
    for (id, fields) in [
        (
            "failing",
            vec![
                (
                    "options.order".to_string(),
                    "too large: \"40\" > 12".to_string(),
                ),
                ("model_id".to_string(), "has D1 ≠ 0".to_string()),
            ],
        ),
        ("plain", Vec::new()),
    ] {
        store.enqueue_job(&job(id, "d", 15), lim(9)).await.unwrap();
        let claimed = store
            .claim_next_job("w3", at(15), at(25))
            .await
            .unwrap()
            .unwrap();
        assert_eq!(claimed.id, id);
        let error = JobError {
            title: "invalid".into(),
            detail: "d".into(),
            fields,
        };
        let failed = JobOutcome::Failed(error.clone());
        assert!(store.finish_job(id, "w3", &failed, at(16)).await.unwrap());
        let done = store.get_job(T, id).await.unwrap().unwrap();
        assert_eq!((done.status, done.error), (JobStatus::Failed, Some(error)));
    }

    // An analysis is kept with the job, not as a model; only the holder writes it, and only
    // the job's tenant reads it back.
    store
        .enqueue_job(&job("analysis", "d", 17), lim(9))
        .await
        .unwrap();
    let claimed = store
        .claim_next_job("w4", at(17), at(27))
        .await
        .unwrap()
        .unwrap();
    assert!(!claimed.has_result);
    let document = r#"{"velocities":[1.0,2.5],"modes":[],"crossings":[],"note":"é"}"#;
    let analysed = JobOutcome::Analysed {
        result: document.into(),
    };
    assert!(!store
        .finish_job("analysis", "w3", &analysed, at(18))
        .await
        .unwrap());
    assert_eq!(store.get_job_result(T, "analysis").await.unwrap(), None);
    assert!(store
        .finish_job("analysis", "w4", &analysed, at(18))
        .await
        .unwrap());
    let done = store.get_job(T, "analysis").await.unwrap().unwrap();
    assert_eq!(
        (done.status, done.model_id, done.has_result, done.progress),
        (JobStatus::Succeeded, None, true, 1.0)
    );
    assert_eq!(
        store
            .get_job_result(T, "analysis")
            .await
            .unwrap()
            .as_deref(),
        Some(document)
    );
    assert_eq!(
        store.get_job_result("other", "analysis").await.unwrap(),
        None
    );
    let listed = store
        .list_jobs(
            T,
            None,
            Some(JobStatus::Succeeded),
            &PageRequest {
                limit: 50,
                after: None,
            },
        )
        .await
        .unwrap();
    assert!(listed.iter().any(|j| j.id == "analysis" && j.has_result));
    assert!(!store.get_job(T, "old").await.unwrap().unwrap().has_result);

    // the document counts toward the tenant's storage, in bytes of its UTF-8 text (é is two),
    // until it is deleted: by the tenant only, and with `only_owner` by the job's owner only
    let before = store.storage_used(T).await.unwrap();
    let drop = |tenant: &'static str, owner: Option<&'static str>| {
        let store = store.clone();
        async move {
            store
                .delete_job_result(tenant, "analysis", owner)
                .await
                .unwrap()
        }
    };
    assert_eq!(drop("other", None).await, DeleteOutcome::NotFound);
    assert_eq!(drop(T, Some("someone else")).await, DeleteOutcome::NotOwner);
    assert_eq!(drop(T, None).await, DeleteOutcome::Deleted);
    assert_eq!(
        store.storage_used(T).await.unwrap(),
        before - document.len() as u64
    );
    assert_eq!(drop(T, None).await, DeleteOutcome::NotFound);
    assert!(
        !store
            .get_job(T, "analysis")
            .await
            .unwrap()
            .unwrap()
            .has_result
    );
    assert_eq!(
        store.delete_model(T, "m1", None).await.unwrap(),
        DeleteOutcome::Deleted
    );
    assert_eq!(
        store.delete_dataset(T, "d", None).await.unwrap(),
        DeleteOutcome::Deleted
    );
}

pub async fn expiry_release_and_attempts(store: Arc<dyn Store>) {
    store.insert_dataset(&dataset("d", 0), "{}").await.unwrap();
    store.enqueue_job(&job("j", "d", 1), lim(9)).await.unwrap();
    store.enqueue_job(&job("c", "d", 2), lim(9)).await.unwrap();

    // A lease that ran out goes back to the queue; nothing happens before it runs out.
    store
        .claim_next_job("dead", at(10), at(20))
        .await
        .unwrap()
        .unwrap();
    let r = store
        .requeue_expired(at(19), &policy(2, 1.0))
        .await
        .unwrap();
    assert_eq!((r.requeued, r.failed), (0, 0));
    let r = store
        .requeue_expired(at(21), &policy(2, 1.0))
        .await
        .unwrap();
    assert_eq!((r.requeued, r.failed), (1, 0));
    let j = store.get_job(T, "j").await.unwrap().unwrap();
    assert_eq!((j.status, j.attempts), (JobStatus::Queued, 1));

    // Released by a shutdown: queued again, the interrupted attempt not counted.
    store
        .claim_next_job("w", at(22), at(40))
        .await
        .unwrap()
        .unwrap();
    assert!(store.release_job("j", "w").await.unwrap());
    assert_eq!(store.get_job(T, "j").await.unwrap().unwrap().attempts, 1);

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
    store.cancel_job(T, "c", None, at(24)).await.unwrap();
    let r = store
        .requeue_expired(at(31), &policy(2, 1.0))
        .await
        .unwrap();
    assert_eq!(r.failed, 1);
    let j = store.get_job(T, "j").await.unwrap().unwrap();
    assert_eq!(j.status, JobStatus::Failed);
    assert_eq!(
        j.error.map(|e| e.title).as_deref(),
        Some("attempts exhausted")
    );
    assert_eq!(
        store.get_job(T, "c").await.unwrap().unwrap().status,
        JobStatus::Cancelled
    );

    // A queued job is cancelled at once.
    store.enqueue_job(&job("q", "d", 3), lim(9)).await.unwrap();
    let CancelOutcome::Cancelled(q) = store.cancel_job(T, "q", None, at(32)).await.unwrap() else {
        panic!("a queued job is cancelled at once");
    };
    assert_eq!(
        (q.status, q.finished_at),
        (JobStatus::Cancelled, Some(at(32)))
    );
    assert!(matches!(
        store.cancel_job(T, "zz", None, at(32)).await.unwrap(),
        CancelOutcome::NotFound
    ));
}

/// A requeued job waits out its backoff: the n-th retry between half and all of
/// base · 2^(n−1) (capped), whatever the jitter drew.
pub async fn requeue_backs_off(store: Arc<dyn Store>) {
    let p = RetryPolicy {
        max_attempts: 9,
        backoff_base: std::time::Duration::from_secs(10),
        backoff_max: std::time::Duration::from_secs(25),
    };
    store.insert_dataset(&dataset("d", 0), "{}").await.unwrap();
    store.enqueue_job(&job("j", "d", 1), lim(9)).await.unwrap();
    // (attempt, earliest claim, latest claim) in ms after the requeue at 100 s:
    // 10 s · [0.5, 1], 20 s · [0.5, 1], then the cap of 25 s · [0.5, 1].
    let mut now = 100_000;
    for (attempt, lo, hi) in [(1, 5_000, 10_000), (2, 10_000, 20_000), (3, 12_500, 25_000)] {
        let j = store
            .claim_next_job("w", millis(now - 10_000), millis(now - 1))
            .await
            .unwrap()
            .unwrap();
        assert_eq!(j.attempts, attempt);
        let r = store.requeue_expired(millis(now), &p).await.unwrap();
        assert_eq!(r.requeued, 1);
        assert!(store
            .claim_next_job("w", millis(now + lo - 1), millis(now + lo))
            .await
            .unwrap()
            .is_none());
        let queued = store.get_job(T, "j").await.unwrap().unwrap();
        assert_eq!(queued.status, JobStatus::Queued);
        // claimed at the latest possible end of the backoff, then left to expire again
        now += hi + 10_000;
    }
    assert!(store
        .claim_next_job("w", millis(now - 10_000), millis(now - 1))
        .await
        .unwrap()
        .is_some());
    assert!(store.model_exists(T, "nope").await.is_ok_and(|e| !e));
    store.insert_model(&model("m"), "{}").await.unwrap();
    assert!(store.model_exists(T, "m").await.unwrap());
}

/// Many workers claiming at once never get the same job, and together they get them all.
pub async fn concurrent_claims_are_exclusive(store: Arc<dyn Store>) {
    store.insert_dataset(&dataset("d", 0), "{}").await.unwrap();
    let n = 60;
    for i in 0..n {
        store
            .enqueue_job(&job(&format!("j{i:03}"), "d", i), lim(1_000))
            .await
            .unwrap();
    }
    let mut tasks = Vec::new();
    for w in 0..6 {
        let store = store.clone();
        tasks.push(tokio::spawn(async move {
            let mut mine = Vec::new();
            let worker = format!("w{w}");
            while let Some(j) = store
                .claim_next_job(&worker, at(100), at(200))
                .await
                .unwrap()
            {
                let outcome = JobOutcome::Succeeded {
                    model: model(&format!("m-{}", j.id)),
                    body: "{}".into(),
                };
                assert!(store
                    .finish_job(&j.id, &worker, &outcome, at(101))
                    .await
                    .unwrap());
                mine.push(j.id);
            }
            mine
        }));
    }
    let mut all = Vec::new();
    for t in tasks {
        all.extend(t.await.unwrap());
    }
    let total = all.len();
    all.sort();
    all.dedup();
    assert_eq!((total, all.len()), (n as usize, n as usize));
    let models = store.list_models(T, &page(500, None)).await.unwrap();
    assert_eq!(models.len(), n as usize);
}

/// Tenants are enforced by the store's own queries (issue 12): another tenant's id is not
/// found by any read, list, cursor, delete, cancel or enqueue; within a tenant a delete or
/// cancel narrowed to an owner refuses another owner's object; the per-owner job limit
/// counts queued and running jobs of that owner only; storage is summed per tenant.
pub async fn tenants_are_isolated(store: Arc<dyn Store>) {
    let owned = |id: &str, t: i64, tenant: &str, owner: &str| DatasetRecord {
        tenant: tenant.into(),
        owner: owner.into(),
        ..dataset(id, t)
    };
    store
        .insert_dataset(&owned("a1", 1, "ta", "alice"), "{\"a\":1}")
        .await
        .unwrap();
    store
        .insert_dataset(&owned("a2", 2, "ta", "carol"), "{\"a\":2}")
        .await
        .unwrap();
    store
        .insert_dataset(&owned("b1", 3, "tb", "bob"), "{\"b\":1}")
        .await
        .unwrap();

    // reads and lists see only the tenant's rows; a cursor made from a foreign row finds
    // nothing of the other tenant either
    assert!(store.get_dataset("tb", "a1").await.unwrap().is_none());
    assert!(store.get_dataset_body("tb", "a1").await.unwrap().is_none());
    assert_eq!(
        store.get_dataset("ta", "a1").await.unwrap().unwrap().owner,
        "alice"
    );
    let ids = |v: Vec<DatasetRecord>| v.into_iter().map(|d| d.id).collect::<Vec<_>>();
    assert_eq!(
        ids(store.list_datasets("ta", &page(10, None)).await.unwrap()),
        ["a2", "a1"]
    );
    assert_eq!(
        ids(store.list_datasets("tb", &page(10, None)).await.unwrap()),
        ["b1"]
    );
    let foreign = Cursor {
        created_at: at(3),
        id: "b1".into(),
    };
    assert_eq!(
        ids(store
            .list_datasets("ta", &page(10, Some(foreign.clone())))
            .await
            .unwrap()),
        ["a2", "a1"]
    );
    assert!(store
        .list_datasets(
            "tb",
            &page(
                10,
                Some(Cursor {
                    created_at: at(2),
                    id: "a2".into()
                })
            )
        )
        .await
        .unwrap()
        .is_empty());

    // 9 bytes per dataset record, 7 per model body
    assert_eq!(store.storage_used("ta").await.unwrap(), 18);
    assert_eq!(store.storage_used("tb").await.unwrap(), 9);
    assert_eq!(store.storage_used("nobody").await.unwrap(), 0);

    // deletes: a foreign id is not found (and stays), another owner's is refused
    assert_eq!(
        store.delete_dataset("tb", "a1", None).await.unwrap(),
        DeleteOutcome::NotFound
    );
    assert_eq!(
        store
            .delete_dataset("ta", "a1", Some("carol"))
            .await
            .unwrap(),
        DeleteOutcome::NotOwner
    );
    assert!(store.get_dataset("ta", "a1").await.unwrap().is_some());

    // jobs cannot name a foreign input
    let new_job = |id: &str, input: &str, tenant: &str, owner: &str| NewJob {
        tenant: tenant.into(),
        owner: owner.into(),
        ..job(id, input, 10)
    };
    assert!(matches!(
        store
            .enqueue_job(&new_job("x", "a1", "tb", "bob"), lim(9))
            .await
            .unwrap(),
        EnqueueOutcome::InputMissing
    ));
    assert!(store.get_job("tb", "x").await.unwrap().is_none());
    let one_each = EnqueueLimits {
        queue_length: 99,
        owner_active: Some(1),
    };
    for (id, owner) in [("ja", "alice"), ("jc", "carol")] {
        assert!(matches!(
            store
                .enqueue_job(&new_job(id, "a1", "ta", owner), one_each)
                .await
                .unwrap(),
            EnqueueOutcome::Queued
        ));
    }
    assert!(matches!(
        store
            .enqueue_job(&new_job("ja2", "a1", "ta", "alice"), one_each)
            .await
            .unwrap(),
        EnqueueOutcome::OwnerLimit
    ));
    assert!(store.get_job("ta", "ja2").await.unwrap().is_none());
    // the same owner name in another tenant is another owner
    store
        .insert_dataset(&owned("b2", 4, "tb", "alice"), "{}")
        .await
        .unwrap();
    assert!(matches!(
        store
            .enqueue_job(&new_job("jb", "b2", "tb", "alice"), one_each)
            .await
            .unwrap(),
        EnqueueOutcome::Queued
    ));

    let job_ids = |v: Vec<JobRecord>| v.into_iter().map(|j| j.id).collect::<Vec<_>>();
    assert_eq!(
        job_ids(
            store
                .list_jobs("ta", Some("alice"), None, &page(10, None))
                .await
                .unwrap()
        ),
        ["ja"]
    );
    let mut all = job_ids(
        store
            .list_jobs("ta", None, None, &page(10, None))
            .await
            .unwrap(),
    );
    all.sort();
    assert_eq!(all, ["ja", "jc"]);
    assert_eq!(
        job_ids(
            store
                .list_jobs("tb", None, None, &page(10, None))
                .await
                .unwrap()
        ),
        ["jb"]
    );
    assert_eq!(
        store.get_job("ta", "ja").await.unwrap().unwrap().owner,
        "alice"
    );
    assert!(store.get_job("tb", "ja").await.unwrap().is_none());

    // cancels: foreign not found (still queued), another owner's refused
    assert!(matches!(
        store.cancel_job("tb", "ja", None, at(11)).await.unwrap(),
        CancelOutcome::NotFound
    ));
    assert!(matches!(
        store
            .cancel_job("ta", "ja", Some("carol"), at(11))
            .await
            .unwrap(),
        CancelOutcome::NotOwner
    ));
    assert_eq!(
        store.get_job("ta", "ja").await.unwrap().unwrap().status,
        JobStatus::Queued
    );
    assert!(matches!(
        store
            .cancel_job("ta", "ja", Some("alice"), at(11))
            .await
            .unwrap(),
        CancelOutcome::Cancelled(_)
    ));
    // a cancelled job no longer counts against its owner
    assert!(matches!(
        store
            .enqueue_job(&new_job("ja3", "a1", "ta", "alice"), one_each)
            .await
            .unwrap(),
        EnqueueOutcome::Queued
    ));

    // models: the same rules, and the model a worker stores keeps the record's tenant
    let m = ModelRecord {
        tenant: "ta".into(),
        owner: "alice".into(),
        ..model("ma")
    };
    store.insert_model(&m, "{\"x\":1}").await.unwrap();
    assert_eq!(store.storage_used("ta").await.unwrap(), 25);
    assert!(store.get_model("tb", "ma").await.unwrap().is_none());
    assert!(store.get_model_body("tb", "ma").await.unwrap().is_none());
    assert!(!store.model_exists("tb", "ma").await.unwrap());
    assert!(store.model_exists("ta", "ma").await.unwrap());
    assert!(store
        .list_models("tb", &page(10, None))
        .await
        .unwrap()
        .is_empty());
    assert_eq!(
        store.delete_model("tb", "ma", None).await.unwrap(),
        DeleteOutcome::NotFound
    );
    assert_eq!(
        store.delete_model("ta", "ma", Some("carol")).await.unwrap(),
        DeleteOutcome::NotOwner
    );
    assert_eq!(
        store.delete_model("ta", "ma", None).await.unwrap(),
        DeleteOutcome::Deleted
    );

    // claims serve every tenant; the job row carries its tenant and owner to the worker
    let claimed = store
        .claim_next_job("w", at(20), at(30))
        .await
        .unwrap()
        .unwrap();
    // oldest first, then by id: ja3, jb and jc were queued at the same instant
    assert_eq!(
        (
            claimed.id.as_str(),
            claimed.tenant.as_str(),
            claimed.owner.as_str()
        ),
        ("ja3", "ta", "alice")
    );
}

/// The outcome of opening a store whose schema a newer aerorom migrated.
pub async fn refuses_newer(url: &str) -> String {
    match super::open(url, 2).await {
        Ok(_) => panic!("a schema newer than the binary's was accepted"),
        Err(e) => e.message,
    }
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
    async fn requeue_backs_off() {
        let (_dir, store) = open().await;
        super::requeue_backs_off(store).await;
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn tenants_are_isolated() {
        let (_keep, store) = open().await;
        super::tenants_are_isolated(store).await;
    }

    #[tokio::test]
    async fn concurrent_claims_are_exclusive() {
        let (_dir, store) = open().await;
        super::concurrent_claims_are_exclusive(store).await;
    }

    #[tokio::test]
    async fn a_newer_schema_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let url = format!("sqlite://{}/store.db?mode=rwc", dir.path().display());
        drop(super::super::open(&url, 2).await.unwrap());
        let pool = sqlx::SqlitePool::connect(&url).await.unwrap();
        sqlx::query(
            "INSERT INTO _sqlx_migrations (version, description, success, checksum, \
             execution_time) VALUES (99991231000000, 'from the future', 1, x'00', 0)",
        )
        .execute(&pool)
        .await
        .unwrap();
        pool.close().await;
        let message = super::refuses_newer(&url).await;
        assert!(message.contains("newer"), "{message}");
        assert!(message.contains("99991231000000"), "{message}");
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
        assert!(store.get_dataset(T, "kept").await.unwrap().is_some());
    }
}

/// The same checks on PostgreSQL: every test gets a database of its own on the local server
/// (`AEROROM_TEST_POSTGRES_URL`, default postgres://postgres@127.0.0.1:5432/test), dropped
/// afterwards; an unreachable server fails the test.
mod postgres_store {
    use super::*;
    use crate::service::store::pg_test::TestDatabase;

    async fn open() -> (TestDatabase, Arc<dyn Store>) {
        let db = TestDatabase::create().await;
        let store = super::super::open(&db.url, 8).await.unwrap();
        (db, store)
    }

    #[tokio::test]
    async fn datasets_and_paging() {
        let (_db, store) = open().await;
        super::datasets_and_paging(store).await;
    }

    #[tokio::test]
    async fn queue_rules() {
        let (_db, store) = open().await;
        super::queue_rules(store).await;
    }

    #[tokio::test]
    async fn jobs_on_models() {
        let (_db, store) = open().await;
        super::jobs_on_models(store).await;
    }

    #[tokio::test]
    async fn claims_leases_and_finishing() {
        let (_db, store) = open().await;
        super::claims_leases_and_finishing(store).await;
    }

    #[tokio::test]
    async fn expiry_release_and_attempts() {
        let (_db, store) = open().await;
        super::expiry_release_and_attempts(store).await;
    }

    #[tokio::test]
    async fn requeue_backs_off() {
        let (_db, store) = open().await;
        super::requeue_backs_off(store).await;
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn tenants_are_isolated() {
        let (_keep, store) = open().await;
        super::tenants_are_isolated(store).await;
    }

    #[tokio::test]
    async fn concurrent_claims_are_exclusive() {
        let (_db, store) = open().await;
        super::concurrent_claims_are_exclusive(store).await;
    }

    #[tokio::test]
    async fn a_newer_schema_is_refused() {
        let db = TestDatabase::create().await;
        drop(super::super::open(&db.url, 2).await.unwrap());
        let pool = sqlx::PgPool::connect(&db.url).await.unwrap();
        sqlx::query(
            "INSERT INTO _sqlx_migrations (version, description, success, checksum, \
             execution_time) VALUES (99991231000000, 'from the future', TRUE, '\\x00', 0)",
        )
        .execute(&pool)
        .await
        .unwrap();
        pool.close().await;
        let message = super::refuses_newer(&db.url).await;
        assert!(message.contains("newer"), "{message}");
        assert!(message.contains("99991231000000"), "{message}");
    }

    #[tokio::test]
    async fn reopening_migrates_once_and_keeps_data() {
        let db = TestDatabase::create().await;
        let store = super::super::open(&db.url, 2).await.unwrap();
        store
            .insert_dataset(&dataset("kept", 0), "{}")
            .await
            .unwrap();
        drop(store);
        let store = super::super::open(&db.url, 2).await.unwrap();
        assert!(store.get_dataset(T, "kept").await.unwrap().is_some());
    }

    /// Subscribes now; the future tells whether `want` arrived within `within`.
    fn expect(
        store: &Arc<dyn Store>,
        want: StoreEvent,
        within: std::time::Duration,
    ) -> impl std::future::Future<Output = bool> {
        let mut events = store.subscribe().expect("PostgreSQL relays events");
        async move {
            let wanted = async move {
                loop {
                    match events.recv().await {
                        Ok(e) if e == want => return,
                        Ok(_) | Err(tokio::sync::broadcast::error::RecvError::Lagged(_)) => {}
                        Err(_) => std::future::pending::<()>().await,
                    }
                }
            };
            tokio::time::timeout(within, wanted).await.is_ok()
        }
    }

    /// A queued job and a deleted model reach another instance's store as events.
    #[tokio::test]
    async fn notifications_reach_other_instances() {
        let (db, a) = open().await;
        let b = super::super::open(&db.url, 2).await.unwrap();
        a.insert_dataset(&dataset("d", 0), "{}").await.unwrap();
        a.insert_model(&model("m"), "{}").await.unwrap();
        // b's listener connects in the background: probe with jobs until one is heard
        let mut heard = false;
        for i in 0..50 {
            let probe = expect(
                &b,
                StoreEvent::JobQueued,
                std::time::Duration::from_millis(200),
            );
            a.enqueue_job(&job(&format!("j{i}"), "d", i), lim(999))
                .await
                .unwrap();
            if probe.await {
                heard = true;
                break;
            }
        }
        assert!(heard, "no JobQueued notification reached the other store");
        let deleted = expect(
            &b,
            StoreEvent::ModelDeleted("m".into()),
            std::time::Duration::from_secs(10),
        );
        assert_eq!(
            a.delete_model(T, "m", None).await.unwrap(),
            DeleteOutcome::Deleted
        );
        assert!(deleted.await, "the deletion was not relayed");
    }
}
