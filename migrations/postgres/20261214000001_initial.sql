-- aerorom store, PostgreSQL: the same tables as migrations/sqlite/, with native types.
-- Timestamps are timestamptz (microseconds, the API's precision). Bodies (the dataset as
-- posted, the serialized engine model) are bytea: stored and returned byte for byte, without
-- the parsing and normalization jsonb would add (see the README's PostgreSQL section for the
-- measured insert and read times). Options, source and quality are small and stay jsonb.

CREATE TABLE datasets (
    id             text PRIMARY KEY,
    name           text NOT NULL,
    description    text,
    n_inputs       bigint NOT NULL,
    n_outputs      bigint NOT NULL,
    n_frequencies  bigint NOT NULL,
    frequency_unit text NOT NULL,
    parameter      text,
    mach           jsonb,
    size_bytes     bigint NOT NULL,
    body           bytea NOT NULL,
    created_at     timestamptz NOT NULL
);
CREATE INDEX datasets_page ON datasets (created_at DESC, id DESC);

CREATE TABLE models (
    id             text PRIMARY KEY,
    name           text NOT NULL,
    kind           text NOT NULL,
    time_domain    text NOT NULL,
    sampling_time  double precision,
    frequency_unit text NOT NULL,
    form           text NOT NULL,
    model_order    bigint NOT NULL,
    n_inputs       bigint NOT NULL,
    n_outputs      bigint NOT NULL,
    mach_lo        double precision,
    mach_hi        double precision,
    source         jsonb,
    quality        jsonb,
    body           bytea NOT NULL,
    created_at     timestamptz NOT NULL
);
CREATE INDEX models_page ON models (created_at DESC, id DESC);

-- dataset_id and model_id have no foreign key: a finished job keeps naming its input after
-- that input is deleted (the 409 rule protects only queued and running jobs).
-- run_after: a job requeued after its worker died waits until then (exponential backoff
-- with jitter), so a job that kills its workers does not cycle through the fleet at once.
CREATE TABLE jobs (
    id               text PRIMARY KEY,
    kind             text NOT NULL,
    dataset_id       text,
    model_id         text,
    status           text NOT NULL,
    progress         double precision NOT NULL DEFAULT 0,
    request_options  jsonb NOT NULL,
    resolved_options jsonb NOT NULL,
    error_title      text,
    error_detail     text,
    result_model_id  text,
    attempts         integer NOT NULL DEFAULT 0,
    cancel_requested boolean NOT NULL DEFAULT false,
    lease_owner      text,
    lease_expires_at timestamptz,
    run_after        timestamptz,
    created_at       timestamptz NOT NULL,
    started_at       timestamptz,
    finished_at      timestamptz
);
CREATE INDEX jobs_page ON jobs (created_at DESC, id DESC);
-- the claim's scan: queued jobs, oldest first
CREATE INDEX jobs_queued ON jobs (created_at, id) WHERE status = 'queued';
-- the reaper's scan: running jobs by lease expiry
CREATE INDEX jobs_leases ON jobs (lease_expires_at) WHERE status = 'running';
CREATE INDEX jobs_dataset ON jobs (dataset_id, status);
CREATE INDEX jobs_model ON jobs (model_id, status);
