-- 0001: jobs and their stored results. Applied once, in a transaction; never edit it,
-- add 0002_*.sql instead.
CREATE TABLE jobs (
    seq         INTEGER PRIMARY KEY AUTOINCREMENT, -- submission order (paging, recovery)
    id          TEXT    NOT NULL UNIQUE,           -- public id
    state       TEXT    NOT NULL CHECK (state IN
                    ('queued','running','succeeded','failed','cancelled')),
    progress    REAL    NOT NULL DEFAULT 0,
    label       TEXT    NOT NULL DEFAULT '',
    created_at  TEXT    NOT NULL,                  -- RFC 3339 UTC, millisecond precision
    started_at  TEXT,
    finished_at TEXT,
    request     BLOB    NOT NULL,                  -- the body as received: what a run parses
    input       TEXT    NOT NULL,                  -- canonical input JSON (api_request_to_json)
    idem_key    TEXT    UNIQUE,                    -- Idempotency-Key header, if any
    error       TEXT,
    summary     TEXT,                              -- summary JSON of a succeeded run
    attempts    INTEGER NOT NULL DEFAULT 0,        -- times a worker started it
    n_samples   INTEGER,
    t0          REAL,
    fs          REAL,
    run_seconds REAL
);
CREATE INDEX jobs_state_seq ON jobs (state, seq);

-- One row per (job, signal, kind): kind 0 = the kept record, float32 little-endian;
-- kind 1 = Hann linear amplitude spectrum, float32 little-endian (n/2+1 bins).
CREATE TABLE results (
    job_seq INTEGER NOT NULL REFERENCES jobs (seq) ON DELETE CASCADE,
    signal  INTEGER NOT NULL,
    kind    INTEGER NOT NULL,
    data    BLOB    NOT NULL,
    PRIMARY KEY (job_seq, signal, kind)
);
