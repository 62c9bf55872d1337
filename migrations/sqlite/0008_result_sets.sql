-- 0008: result sets (issue 20). A job's results (records, spectra, TSA, summary and
-- indicators) are a set of their own that every job with those results refers to
-- (jobs.result_seq, a foreign key): the job that ran and every job that reuses it. A set
-- lives while any job refers to it and is deleted with the last one, so a reuse can never
-- point at deleted rows and a delete hands nothing over. A reusing row holds no copy of
-- the summary or the indicators.
CREATE TABLE result_sets (
    seq        INTEGER PRIMARY KEY AUTOINCREMENT,
    origin     INTEGER NOT NULL, -- seq of the job that computed it (for people; may be gone)
    physics    TEXT,             -- the jobs' physics key (0003), what reuse looks up
    keep       INTEGER,          -- the signals stored in results/tsa as a bit set (NULL: all)
    summary    BLOB,             -- deflated summary JSON (or TEXT of rows from before)
    indicators BLOB,             -- as in 0004
    n_samples  INTEGER,
    t0         REAL,
    fs         REAL
);
CREATE INDEX result_sets_physics ON result_sets (physics) WHERE physics IS NOT NULL;

-- The sets of the results stored so far: one per succeeded job that ran itself (or that
-- took results over from a deleted source), numbered by that job's seq, so the rows of
-- results and tsa keep their key and their bytes.
INSERT INTO result_sets (seq, origin, physics, keep, summary, indicators, n_samples, t0, fs)
    SELECT seq, seq, physics, keep, summary, indicators, n_samples, t0, fs FROM jobs
    WHERE state = 'succeeded' AND reused_from IS NULL;

ALTER TABLE jobs ADD COLUMN result_seq INTEGER REFERENCES result_sets (seq);
UPDATE jobs SET result_seq = seq WHERE state = 'succeeded' AND reused_from IS NULL;
UPDATE jobs SET result_seq = reused_from
    WHERE state = 'succeeded' AND reused_from IN (SELECT seq FROM result_sets);
-- A reuse whose source is gone (issue 20's race; none expected on SQLite) runs again.
UPDATE jobs SET state = 'queued', progress = 0, started_at = NULL, finished_at = NULL,
    node = NULL, lease_until = NULL, reused_from = NULL
    WHERE state = 'succeeded' AND result_seq IS NULL;
UPDATE jobs SET summary = NULL, indicators = NULL, n_samples = NULL, t0 = NULL, fs = NULL;
CREATE INDEX jobs_result ON jobs (result_seq) WHERE result_seq IS NOT NULL;
-- Reuse looks sets up by physics now; reused_from is only for people.
DROP INDEX jobs_physics;
DROP INDEX jobs_reused;

-- results and tsa keyed by their set (SQLite cannot change a foreign key in place: the
-- tables are made again with the same rows).
CREATE TABLE results_new (
    set_seq INTEGER NOT NULL REFERENCES result_sets (seq) ON DELETE CASCADE,
    signal  INTEGER NOT NULL,
    kind    INTEGER NOT NULL,
    data    BLOB    NOT NULL,
    PRIMARY KEY (set_seq, signal, kind)
);
INSERT INTO results_new (set_seq, signal, kind, data)
    SELECT job_seq, signal, kind, data FROM results
    WHERE job_seq IN (SELECT seq FROM result_sets);
DROP TABLE results;
ALTER TABLE results_new RENAME TO results;

CREATE TABLE tsa_new (
    set_seq     INTEGER NOT NULL REFERENCES result_sets (seq) ON DELETE CASCADE,
    signal      INTEGER NOT NULL,
    shaft       INTEGER NOT NULL CHECK (shaft IN (0, 1)),
    revolutions INTEGER NOT NULL,
    points      INTEGER NOT NULL,
    data        BLOB    NOT NULL,
    PRIMARY KEY (set_seq, signal, shaft)
);
INSERT INTO tsa_new (set_seq, signal, shaft, revolutions, points, data)
    SELECT job_seq, signal, shaft, revolutions, points, data FROM tsa
    WHERE job_seq IN (SELECT seq FROM result_sets);
DROP TABLE tsa;
ALTER TABLE tsa_new RENAME TO tsa;
