-- 0005: several nodes on one database (issue 14). A claim is a lease: node names the
-- claimer, lease_until its expiry (milliseconds since the epoch on the database's clock),
-- and attempts (0001) is the claim number that every write about the running job checks,
-- so a node that lost its claim cannot finish the job. cancel_requested: a cancel asked on
-- any node, seen by the owner's heartbeat. Running rows are few: jobs_state_seq finds them.
ALTER TABLE jobs ADD COLUMN node TEXT;
ALTER TABLE jobs ADD COLUMN lease_until INTEGER;
ALTER TABLE jobs ADD COLUMN cancel_requested INTEGER NOT NULL DEFAULT 0;
-- The queue of single jobs, oldest first (srv_store_claim_queued), without walking past the
-- queued jobs of studies that jobs_state_seq holds in between.
CREATE INDEX jobs_single_queue ON jobs (seq) WHERE state = 'queued' AND study_seq IS NULL;

-- One row per node start (id: host-pid-random). heartbeat_at (RFC 3339) is for people,
-- heartbeat_ms (database clock) for the alive test; left_at is set by a clean stop.
CREATE TABLE nodes (
    id           TEXT    PRIMARY KEY,
    host         TEXT    NOT NULL DEFAULT '',
    started_at   TEXT    NOT NULL,
    heartbeat_at TEXT    NOT NULL,
    heartbeat_ms INTEGER NOT NULL,
    workers      INTEGER NOT NULL DEFAULT 0,
    busy         INTEGER NOT NULL DEFAULT 0,
    jobs_done    INTEGER NOT NULL DEFAULT 0,
    lease_ms     INTEGER NOT NULL,
    left_at      TEXT
);
