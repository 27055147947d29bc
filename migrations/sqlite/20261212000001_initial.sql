-- aerorom store, SQLite. Timestamps are RFC 3339 UTC text with a fixed number of fraction
-- digits, so text order is time order (paging and lease expiry compare them as text).

CREATE TABLE datasets (
    id             TEXT PRIMARY KEY NOT NULL,
    name           TEXT NOT NULL,
    description    TEXT,
    n_inputs       INTEGER NOT NULL,
    n_outputs      INTEGER NOT NULL,
    n_frequencies  INTEGER NOT NULL,
    frequency_unit TEXT NOT NULL,
    parameter      TEXT,
    mach_json      TEXT,
    size_bytes     INTEGER NOT NULL,
    body           TEXT NOT NULL,
    created_at     TEXT NOT NULL
);
CREATE INDEX datasets_page ON datasets (created_at DESC, id DESC);

CREATE TABLE models (
    id             TEXT PRIMARY KEY NOT NULL,
    name           TEXT NOT NULL,
    kind           TEXT NOT NULL,
    time_domain    TEXT NOT NULL,
    sampling_time  REAL,
    frequency_unit TEXT NOT NULL,
    form           TEXT NOT NULL,
    model_order    INTEGER NOT NULL,
    n_inputs       INTEGER NOT NULL,
    n_outputs      INTEGER NOT NULL,
    mach_lo        REAL,
    mach_hi        REAL,
    source_json    TEXT,
    quality_json   TEXT,
    body           TEXT NOT NULL,
    created_at     TEXT NOT NULL
);
CREATE INDEX models_page ON models (created_at DESC, id DESC);

-- dataset_id has no foreign key: a finished job keeps naming the dataset it was built from
-- after that dataset is deleted (the 409 rule protects only queued and running jobs).
CREATE TABLE jobs (
    id               TEXT PRIMARY KEY NOT NULL,
    kind             TEXT NOT NULL,
    dataset_id       TEXT,
    model_id         TEXT,
    status           TEXT NOT NULL,
    progress         REAL NOT NULL DEFAULT 0,
    request_options  TEXT NOT NULL,
    resolved_options TEXT NOT NULL,
    error_title      TEXT,
    error_detail     TEXT,
    result_model_id  TEXT,
    attempts         INTEGER NOT NULL DEFAULT 0,
    cancel_requested INTEGER NOT NULL DEFAULT 0,
    lease_owner      TEXT,
    lease_expires_at TEXT,
    created_at       TEXT NOT NULL,
    started_at       TEXT,
    finished_at      TEXT
);
CREATE INDEX jobs_page ON jobs (created_at DESC, id DESC);
CREATE INDEX jobs_queue ON jobs (status, created_at, id);
CREATE INDEX jobs_dataset ON jobs (dataset_id, status);
