-- 0003: studies (API.md, Studies) and the columns of jobs that belong to them, plus the
-- physics key that lets a job reuse the stored results of an identical one.
-- A study's jobs are rows of jobs with study_seq set; their request and input stay empty
-- (regenerated from the study's input by study_index), so a row is small.
CREATE TABLE studies (
    seq        INTEGER PRIMARY KEY AUTOINCREMENT, -- submission order (paging, round-robin)
    id         TEXT    NOT NULL UNIQUE,           -- public id
    label      TEXT    NOT NULL DEFAULT '',
    created_at TEXT    NOT NULL,                  -- RFC 3339 UTC
    input      TEXT    NOT NULL,                  -- canonical study JSON (api_study_to_json)
    njobs      INTEGER NOT NULL,                  -- jobs of the design plus the baseline's
    keep       INTEGER NOT NULL DEFAULT 0,        -- keep.signals as a bit set
    cancelled  INTEGER NOT NULL DEFAULT 0         -- 1 once POST .../cancel was asked
);

-- study_index: job j of the design (0..), or -1-r for replicate r of the baseline.
ALTER TABLE jobs ADD COLUMN study_seq INTEGER REFERENCES studies (seq) ON DELETE CASCADE;
ALTER TABLE jobs ADD COLUMN study_index INTEGER;
-- physics: SHA-256 (hex) of the canonical input without its label, set when the job starts.
ALTER TABLE jobs ADD COLUMN physics TEXT;
-- keep: the signals whose records, spectra and TSA this job has in results/tsa (NULL: all).
ALTER TABLE jobs ADD COLUMN keep INTEGER;
-- reused_from: the seq of the job whose stored results this one shares (it did not run).
ALTER TABLE jobs ADD COLUMN reused_from INTEGER;

CREATE INDEX jobs_study ON jobs (study_seq, state);
CREATE INDEX jobs_queue ON jobs (state, study_seq, seq);
CREATE INDEX jobs_physics ON jobs (physics) WHERE physics IS NOT NULL;
CREATE INDEX jobs_reused ON jobs (reused_from) WHERE reused_from IS NOT NULL;
